"""The registry's former command, `python -m lerobot_dinov3.experiments.local_hub`, kept so that scripts
written for it still start the server. The server is `lerobot_dinov3.hub.server` now (a layer above the
experiments, so this module imports nothing from it: it only runs it, by name, when run as a script)."""

if __name__ == "__main__":
    import runpy
    import sys

    print(
        "lerobot_dinov3.experiments.local_hub moved: run `python -m lerobot_dinov3.hub.server` instead "
        "(same flags); starting it.",
        file=sys.stderr,
        flush=True,
    )
    runpy.run_module("lerobot_dinov3.hub.server", run_name="__main__", alter_sys=True)
