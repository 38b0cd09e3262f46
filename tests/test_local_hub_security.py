"""The local registry against hostile clients: raw HTTP and the real `huggingface_hub` client, with
traversal in repo ids, paths and LFS object ids, absolute paths, symlinks, oversized bodies, and missing,
wrong and other-namespace tokens. Each case: the expected status, nothing written outside the root, and
the repo's files unchanged."""

from __future__ import annotations

import base64
import hashlib
import http.client
import json
import subprocess
import sys
from types import SimpleNamespace
from urllib.parse import quote

import pytest

from conftest import subprocess_env

LAB = "hf_lab_token_0123456789abcdef"
OTHER = "hf_other_token_0123456789abcdef"


@pytest.fixture
def hub(tmp_path):
    from lerobot_dinov3.hub.server import LocalHubServer

    root = tmp_path / "registry"
    with LocalHubServer(root, tokens={LAB: ["lab"], OTHER: ["other"]}) as server:
        server.outside = tmp_path / "outside.txt"
        server.outside.write_text("precious")
        assert _request(server, "POST", "/api/repos/create", {"name": "model", "organization": "lab"}, LAB)[0] == 200
        assert _commit(server, "lab/model", [("config.json", b"{}")], LAB)[0] == 200
        yield server


def _request(hub, method: str, path: str, payload=None, token: str | None = None, body: bytes | None = None,
             headers: dict | None = None):  # fmt: skip
    conn = http.client.HTTPConnection(hub.url.removeprefix("http://"), timeout=30)
    data = body if body is not None else (json.dumps(payload).encode() if payload is not None else b"")
    sent = {"Content-Length": str(len(data)), **(headers or {})}
    if token:
        sent["Authorization"] = f"Bearer {token}"
    conn.request(method, path, body=data, headers=sent)
    response = conn.getresponse()
    result = response.status, response.read(), dict(response.getheaders())
    conn.close()
    return result


def _commit(hub, repo: str, files: list[tuple[str, bytes]], token: str | None, lfs: list[tuple[str, str]] = ()):
    lines = [{"key": "header", "value": {"summary": "test"}}]
    lines += [{"key": "file", "value": {"path": p, "content": base64.b64encode(c).decode(), "encoding": "base64"}}
              for p, c in files]  # fmt: skip
    lines += [{"key": "lfsFile", "value": {"path": p, "oid": oid, "algo": "sha256"}} for p, oid in lfs]
    body = "\n".join(json.dumps(line) for line in lines).encode()
    return _request(hub, "POST", f"/api/models/{repo}/commit/main", token=token, body=body)


def _repo_files(hub) -> dict[str, bytes]:
    """The current revision as a client downloads it."""
    _, tree = hub.hub.snapshot("lab/model")
    return {p.relative_to(tree).as_posix(): p.read_bytes() for p in hub.hub.files(tree)}


def _nothing_outside(hub) -> None:
    assert hub.outside.read_text() == "precious"
    assert sorted(p.name for p in hub.outside.parent.iterdir()) == ["outside.txt", "registry"]


@pytest.mark.parametrize("path", ["../../outside.txt", "../x", "/etc/evil", "a/../../../x", "a\\..\\..\\x",
                                  ".commits.json", ".lfs/abc", "", "a//b", "./a"])  # fmt: skip
def test_commit_paths_that_leave_the_repo_are_rejected(hub, path):
    before = _repo_files(hub)
    status, body, headers = _commit(hub, "lab/model", [(path, b"owned")], LAB)
    assert status == 400 and "invalid file path" in json.loads(body)["error"]
    assert _repo_files(hub) == before
    _nothing_outside(hub)


def test_a_bad_path_anywhere_in_a_commit_writes_nothing(hub):
    before = _repo_files(hub)
    status, _, _ = _commit(hub, "lab/model", [("fine.txt", b"x"), ("../../outside.txt", b"owned")], LAB)
    assert status == 400 and _repo_files(hub) == before


def test_deleting_outside_the_repo_is_rejected(hub):
    body = "\n".join(json.dumps(line) for line in [{"key": "header", "value": {"summary": "x"}},
                                                    {"key": "deletedFile", "value": {"path": "../../outside.txt"}}])  # fmt: skip
    status, _, _ = _request(hub, "POST", "/api/models/lab/model/commit/main", token=LAB, body=body.encode())
    assert status == 400
    _nothing_outside(hub)


def test_a_symlink_in_the_repo_cannot_lead_outside(hub):
    (hub.hub.snapshot("lab/model")[1] / "link").symlink_to(hub.outside.parent)  # planted on the server's disk
    status, body, _ = _request(hub, "GET", "/lab/model/resolve/main/link/outside.txt")
    assert status == 400 and b"precious" not in body
    # A commit through it writes a file of the repo's own: the new revision does not carry the symlink.
    _commit(hub, "lab/model", [("link/outside.txt", b"owned")], LAB)
    _nothing_outside(hub)
    assert b"precious" not in _request(hub, "GET", "/lab/model/resolve/main/link/outside.txt")[1]


@pytest.mark.parametrize("path", ["/lab/model/resolve/main/../../../outside.txt",
                                  "/lab/model/resolve/main/" + quote("../../../outside.txt", safe=""),
                                  "/lab/model/resolve/main/%2e%2e/%2e%2e/%2e%2e/outside.txt",
                                  "/lab/model/resolve/main//etc/passwd"])  # fmt: skip
def test_downloads_never_serve_files_outside_the_repo(hub, path):
    status, body, _ = _request(hub, "GET", path)
    assert status in (400, 404) and b"precious" not in body


@pytest.mark.parametrize("repo", ["lab/..", "..%2F..", "lab/.hidden"])
def test_repo_ids_are_validated(hub, repo):
    status, _, _ = _request(hub, "POST", f"/api/models/{repo}/commit/main", token=LAB, body=b"")
    assert status in (400, 404)
    status, _, _ = _request(hub, "POST", "/api/repos/create", {"name": "..", "organization": "lab"}, LAB)
    assert status == 400
    _nothing_outside(hub)


@pytest.mark.parametrize("oid", ["../../outside.txt", "ABC", "0" * 63, "g" * 64])
def test_lfs_object_ids_must_be_sha256_digests(hub, oid):
    status, _, _ = _request(hub, "POST", "/lab/model.git/info/lfs/objects/batch",
                            {"operation": "upload", "objects": [{"oid": oid, "size": 3}]}, LAB)  # fmt: skip
    assert status == 400
    status, _, _ = _commit(hub, "lab/model", [], LAB, lfs=[("weights.bin", oid)])
    assert status == 400
    _nothing_outside(hub)


def test_lfs_uploads_need_the_ticket_the_batch_call_hands_out(hub):
    data = b"weights" * 100
    oid = hashlib.sha256(data).hexdigest()
    status, _, _ = _request(hub, "PUT", f"/.lfs-upload/{oid}", body=data)
    assert status == 401 and not (hub.hub.root / ".lfs" / oid).exists()
    status, body, _ = _request(hub, "POST", "/lab/model.git/info/lfs/objects/batch",
                               {"operation": "upload", "objects": [{"oid": oid, "size": len(data)}]}, LAB)  # fmt: skip
    href = json.loads(body)["objects"][0]["actions"]["upload"]["href"]
    status, _, _ = _request(hub, "PUT", href.removeprefix(hub.url), body=data)
    assert status == 200 and (hub.hub.root / ".lfs" / oid).read_bytes() == data
    status, _, _ = _request(hub, "PUT", href.removeprefix(hub.url), body=data)  # one use only
    assert status == 401


@pytest.mark.parametrize(("token", "status"), [(None, 401), ("hf_made_up_token", 401), (OTHER, 403)])
def test_writes_need_a_token_for_the_namespace(hub, token, status):
    before = _repo_files(hub)
    got, body, headers = _commit(hub, "lab/model", [("config.json", b"overwritten")], token)
    assert got == status and headers["X-Error-Code"] in ("Unauthorized", "Forbidden")
    assert "error" in json.loads(body)
    assert _request(hub, "POST", "/api/repos/create", {"name": "new", "organization": "lab"}, token)[0] == status
    assert _repo_files(hub) == before and not (hub.hub.root / "lab" / "new").exists()
    assert _request(hub, "GET", "/lab/model/resolve/main/config.json")[0] == 200  # reads stay public


def test_oversized_bodies_are_refused_unread(hub):
    from lerobot_dinov3.hub import server as local_hub

    status, _, _ = _request(hub, "POST", "/api/models/lab/model/commit/main", token=LAB, body=b"",
                            headers={"Content-Length": str(local_hub.MAX_JSON_BODY + 1)})  # fmt: skip
    assert status == 413


def test_private_reads_need_a_known_token(tmp_path):
    from lerobot_dinov3.hub.server import LocalHubServer

    with LocalHubServer(tmp_path / "registry", tokens={LAB: ["lab"]}, private_reads=True) as hub:
        assert _request(hub, "POST", "/api/repos/create", {"name": "model", "organization": "lab"}, LAB)[0] == 200
        assert _request(hub, "GET", "/api/models/lab/model")[0] == 401
        assert _request(hub, "GET", "/api/models/lab/model", token="hf_wrong")[0] == 401
        assert _request(hub, "GET", "/api/models/lab/model", token=LAB)[0] == 200


def test_the_real_client_shows_its_usual_errors_for_bad_tokens(hub, tmp_path):
    (tmp_path / "up").mkdir()
    (tmp_path / "up" / "file.txt").write_text("hello")
    code = ("import sys; from huggingface_hub import HfApi; from huggingface_hub.errors import HfHubHTTPError\n"
            "try:\n"
            f"    HfApi().upload_folder(repo_id='lab/model', folder_path={str(tmp_path / 'up')!r})\n"
            "except HfHubHTTPError as err:\n"
            "    print('status', err.response.status_code); sys.exit(3)\n")  # fmt: skip
    for token, status in ((OTHER, 403), ("hf_made_up_token", 401), (LAB, None)):
        env = subprocess_env(HF_ENDPOINT=hub.url, HF_HUB_DISABLE_XET="1", HF_TOKEN=token)
        env.pop("HF_HUB_OFFLINE")
        result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
        if status is None:
            assert result.returncode == 0, result.stderr[-2000:]
            assert _repo_files(hub)["file.txt"] == b"hello"
        else:
            assert result.returncode == 3 and f"status {status}" in result.stdout, result.stderr[-2000:]
            assert token not in result.stderr + result.stdout  # the client never echoes it; neither do we


def test_tokens_load_from_a_file_or_the_environment(tmp_path, monkeypatch):
    from lerobot_dinov3.hub.server import load_tokens

    (tmp_path / "tokens.json").write_text(json.dumps({LAB: ["lab"]}))
    assert load_tokens(tmp_path / "tokens.json") == {LAB: ["lab"]}
    monkeypatch.setenv("LOCAL_HUB_TOKENS", json.dumps({OTHER: ["*"]}))
    assert load_tokens() == {OTHER: ["*"]}
    (tmp_path / "bad.json").write_text('["not", "a", "mapping"]')
    with pytest.raises(ValueError, match="JSON object"):
        load_tokens(tmp_path / "bad.json")


def test_readers_see_one_revision_or_the_next_never_a_mix(hub):
    """Commits rewrite a.txt and b.txt together; a tree listing taken at any moment shows them equal."""
    import threading

    stop, mixed, seen = threading.Event(), [], set()

    def read() -> None:
        while not stop.is_set():
            status, body, _ = _request(hub, "GET", "/api/models/lab/model/tree/main")
            entries = {e["path"]: e["oid"] for e in json.loads(body)} if status == 200 else {}
            if "a.txt" in entries:
                seen.add(entries["a.txt"])
                if entries["a.txt"] != entries.get("b.txt"):
                    mixed.append(entries)

    reader = threading.Thread(target=read)
    reader.start()
    try:
        for i in range(30):
            content = f"version {i}".encode() * 1000
            assert _commit(hub, "lab/model", [("a.txt", content), ("b.txt", content)], LAB)[0] == 200
    finally:
        stop.set()
        reader.join()
    assert not mixed and len(seen) > 1


def test_a_commit_killed_midway_leaves_the_previous_revision(hub, monkeypatch):
    from lerobot_dinov3.hub import server as local_hub

    before = _repo_files(hub)
    head = hub.hub.head("lab/model")
    writes, original = [], local_hub.Path.write_bytes

    def dies_on_second_file(self, data):
        writes.append(self)
        if len(writes) == 2:
            raise KeyboardInterrupt("killed")  # what a kill mid-commit leaves: the first file written, no more
        return original(self, data)

    monkeypatch.setattr(local_hub.Path, "write_bytes", dies_on_second_file)
    with pytest.raises(KeyboardInterrupt):
        hub.hub.commit("lab/model", [{"kind": "file", "path": "config.json", "content": b"new"},
                                      {"kind": "file", "path": "other.json", "content": b"new"}], "dies")  # fmt: skip
    monkeypatch.undo()
    assert _repo_files(hub) == before and hub.hub.head("lab/model") == head
    status, body, _ = _request(hub, "GET", "/lab/model/resolve/main/config.json")
    assert status == 200 and body == before["config.json"]
    # the next commit clears what the killed one left and goes through
    assert _commit(hub, "lab/model", [("config.json", b"after")], LAB)[0] == 200
    assert _repo_files(hub)["config.json"] == b"after"
    assert not list((hub.hub.root / "lab" / "model" / ".revisions").glob("*.partial"))


def test_a_commit_killed_between_its_history_and_its_head_is_dropped_at_restart(hub, monkeypatch):
    from lerobot_dinov3.hub import server as local_hub

    head = hub.hub.head("lab/model")
    commits = hub.hub.commits("lab/model")

    def killed(self, target):
        raise KeyboardInterrupt("killed")  # after the history entry and the revision, before the head swap

    monkeypatch.setattr(local_hub.Path, "symlink_to", killed)
    with pytest.raises(KeyboardInterrupt):
        hub.hub.commit("lab/model", [{"kind": "file", "path": "config.json", "content": b"new"}], "dies")
    monkeypatch.undo()
    base = hub.hub.root / "lab" / "model"
    assert len(hub.hub.commits("lab/model")) == len(commits) + 1  # the history names the commit that never landed
    restarted = local_hub.LocalHub(hub.hub.root)
    assert restarted.head("lab/model") == head
    assert restarted.commits("lab/model") == commits and restarted.commits("lab/model")[-1]["oid"] == head
    assert sorted(p.name for p in (base / ".revisions").iterdir()) == sorted(c["oid"] for c in commits)


# ---- concurrent pushes and a server process killed mid-push ---------------------------------------------


def _push_code(folder) -> str:
    return (f"from huggingface_hub import HfApi; HfApi().upload_folder(repo_id='lab/model', folder_path={str(folder)!r}, "
            f"commit_message='push from {folder.name}')")  # fmt: skip


def _client_env(url: str) -> dict:
    env = subprocess_env(HF_ENDPOINT=url, HF_HUB_DISABLE_XET="1", HF_TOKEN=LAB)
    env.pop("HF_HUB_OFFLINE")
    return env


def test_concurrent_pushes_to_one_repo_land_whole_one_after_the_other(hub, tmp_path_factory):
    """Two real clients push folders with the same file names at once (a config and an LFS-sized weights
    file each) while a reader takes snapshots: both commits land, and no snapshot pairs one push's config
    with the other's weights."""
    import os
    import threading

    from lerobot_dinov3.hub.server import LFS_THRESHOLD

    pushes, upload_root = {}, tmp_path_factory.mktemp("pushes")
    for name in ("push_a", "push_b"):
        folder = upload_root / name
        folder.mkdir()
        (folder / "config.json").write_text(json.dumps({"from": name}))
        (folder / "weights.bin").write_bytes(name.encode() + os.urandom(LFS_THRESHOLD + 1024))
        pushes[name] = folder
    stop, mixed, seen = threading.Event(), [], set()

    def read() -> None:
        while not stop.is_set():
            _, tree = hub.hub.snapshot("lab/model")
            config, weights = tree / "config.json", tree / "weights.bin"
            if weights.exists():
                pair = (json.loads(config.read_text())["from"], weights.read_bytes()[:6].decode())
                seen.add(pair)
                if pair[0] != pair[1]:
                    mixed.append(pair)

    reader = threading.Thread(target=read)
    reader.start()
    try:
        procs = [subprocess.Popen([sys.executable, "-c", _push_code(folder)], env=_client_env(hub.url),
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
                 for folder in pushes.values()]  # fmt: skip
        outputs = [proc.communicate(timeout=300)[0] for proc in procs]
    finally:
        stop.set()
        reader.join()
    assert all(proc.returncode == 0 for proc in procs), outputs
    assert not mixed and seen
    summaries = [c["summary"] for c in hub.hub.commits("lab/model")]
    assert "push from push_a" in summaries and "push from push_b" in summaries
    final = _repo_files(hub)
    winner = json.loads(final["config.json"])["from"]
    assert final["weights.bin"] == (pushes[winner] / "weights.bin").read_bytes()  # the last push, whole
    assert not list(hub.hub.root.rglob("*.partial"))
    _nothing_outside(hub)


def _start_server(root, tokens_file, port: int = 0) -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen([sys.executable, "-m", "lerobot_dinov3.hub.server", "--root", str(root),
                             "--port", str(port), "--tokens", str(tokens_file)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=subprocess_env())  # fmt: skip
    for line in proc.stdout:
        if line.startswith("Local Hub serving"):
            return proc, line.rsplit(" at ", 1)[1].strip()
    raise AssertionError(f"the server did not start: {proc.wait()}")


def test_a_server_killed_mid_push_keeps_the_previous_revision(tmp_path):
    """The real server process, SIGKILLed while an LFS upload's body is half sent, and then four times at
    random moments during commits of 200 files: after each restart the repo serves the previous revision
    or the new one whole, never a mix, nothing half-written is left or served, and the next push lands."""
    import random
    import time

    root, tokens_file = tmp_path / "registry", tmp_path / "tokens.json"
    tokens_file.write_text(json.dumps({LAB: ["lab"]}))
    proc, url = _start_server(root, tokens_file)
    server = SimpleNamespace(url=url)
    try:
        assert _request(server, "POST", "/api/repos/create", {"name": "model", "organization": "lab"}, LAB)[0] == 200
        assert _commit(server, "lab/model", [("config.json", b"v0")], LAB)[0] == 200

        data = b"x" * (4 * 1024 * 1024)
        oid = hashlib.sha256(data).hexdigest()
        batch = {"operation": "upload", "transfers": ["basic"], "objects": [{"oid": oid, "size": len(data)}]}
        status, body, _ = _request(server, "POST", "/lab/model.git/info/lfs/objects/batch", batch, LAB)
        href = json.loads(body)["objects"][0]["actions"]["upload"]["href"]
        conn = http.client.HTTPConnection(url.removeprefix("http://"), timeout=30)
        conn.putrequest("PUT", href.removeprefix(url))
        conn.putheader("Content-Length", str(len(data)))
        conn.endheaders()
        conn.send(data[: len(data) // 2])
        time.sleep(0.3)
        proc.kill()
        proc.wait()
        conn.close()

        proc, url = _start_server(root, tokens_file)
        server.url = url
        assert _request(server, "GET", "/lab/model/resolve/main/config.json")[1] == b"v0"
        assert not (root / ".lfs" / oid).exists() and not list(root.rglob("*.partial"))
        status, body, _ = _request(server, "POST", "/lab/model.git/info/lfs/objects/batch", batch, LAB)
        assert "upload" in json.loads(body)["objects"][0]["actions"]  # asked for again, from scratch

        rng = random.Random(0)
        for kill in range(1, 5):
            files = [(f"f{n:03d}.txt", f"v{kill}".encode() * 2000) for n in range(200)]
            previous = _request(server, "GET", "/api/models/lab/model/tree/main")[1]
            sender = __import__("threading").Thread(target=_try_commit, args=(server, files))
            sender.start()
            time.sleep(rng.uniform(0.0, 0.4))
            proc.kill()
            proc.wait()
            sender.join()
            proc, url = _start_server(root, tokens_file)
            server.url = url
            tree = {
                e["path"]: e["oid"] for e in json.loads(_request(server, "GET", "/api/models/lab/model/tree/main")[1])
            }
            contents = {_request(server, "GET", f"/lab/model/resolve/main/{p}")[1] for p in tree if p.startswith("f")}
            assert tree == {e["path"]: e["oid"] for e in json.loads(previous)} or contents == {files[0][1]}, kill
            assert len(contents) <= 1, f"kill {kill}: a mix of revisions is served"
            assert not list(root.rglob("*.partial")), f"kill {kill}: half-written files left"
        assert not list(root.rglob("*.partial"))
        assert _commit(server, "lab/model", [("config.json", b"after the kills")], LAB)[0] == 200
        assert _request(server, "GET", "/lab/model/resolve/main/config.json")[1] == b"after the kills"
    finally:
        proc.kill()
        proc.wait()


def _try_commit(server, files) -> None:
    try:
        _commit(server, "lab/model", files, LAB)
    except (ConnectionError, http.client.HTTPException, OSError):
        pass  # the server was killed under it
