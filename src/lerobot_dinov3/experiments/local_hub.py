"""A small Hub-compatible model registry on loopback, for air-gapped labs, CI and `make demo`.

It speaks the subset of the Hugging Face Hub HTTP protocol that `huggingface_hub`'s client uses to create a
repo, upload a folder (regular files inline in the commit, large files through the Git LFS batch API with
basic transfer) and download files again (`hf_hub_download` / `from_pretrained`), so the real client runs
against it unmodified with `HF_ENDPOINT=http://127.0.0.1:PORT` and `HF_HUB_DISABLE_XET=1`.

Repositories live on disk under `root/<owner>/<name>/` (the files of `main`, plus `.commits.json`), LFS
objects under `root/.lfs/<sha256>`. One branch (`main`) per repo; tags are recorded. Authorization headers
are accepted but never stored or logged.

    python -m lerobot_dinov3.experiments.local_hub --root ./registry --port 8765
"""

from __future__ import annotations

import argparse
import base64
import hashlib
import json
import re
import shutil
import threading
import time
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import unquote, urlsplit

LFS_THRESHOLD = 10 * 1024 * 1024  # files above this go through LFS, as on the Hub
_REPO = r"(?P<repo>[^/]+/[^/]+)"
_REV = r"(?P<rev>[^/?]+)"


class LocalHub:
    def __init__(self, root: str | Path):
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)
        (self.root / ".lfs").mkdir(exist_ok=True)
        self.lock = threading.Lock()

    # ---- storage -----------------------------------------------------------------------------------

    def repo_dir(self, repo: str) -> Path:
        if ".." in repo or repo.startswith("."):
            raise KeyError(repo)
        return self.root / repo

    def commits(self, repo: str) -> list[dict]:
        path = self.repo_dir(repo) / ".commits.json"
        return json.loads(path.read_text()) if path.exists() else []

    def head(self, repo: str) -> str:
        commits = self.commits(repo)
        return commits[-1]["oid"] if commits else "0" * 40

    def files(self, repo: str) -> list[Path]:
        base = self.repo_dir(repo)
        return sorted(p for p in base.rglob("*") if p.is_file() and not p.name.startswith(".commits"))

    def create(self, repo: str) -> None:
        with self.lock:
            self.repo_dir(repo).mkdir(parents=True, exist_ok=True)

    def commit(self, repo: str, operations: list[dict], summary: str) -> str:
        base = self.repo_dir(repo)
        with self.lock:
            for op in operations:
                target = base / op["path"]
                if op["kind"] == "delete":
                    target.unlink(missing_ok=True)
                    continue
                target.parent.mkdir(parents=True, exist_ok=True)
                tmp = target.with_name(target.name + ".partial")
                if op["kind"] == "lfs":
                    shutil.copyfile(self.root / ".lfs" / op["oid"], tmp)
                else:
                    tmp.write_bytes(op["content"])
                tmp.replace(target)
            commits = self.commits(repo)
            oid = hashlib.sha1(f"{repo}{len(commits)}{summary}{time.time_ns()}".encode()).hexdigest()
            commits.append({"oid": oid, "summary": summary, "time": time.time()})
            (base / ".commits.json").write_text(json.dumps(commits, indent=1))
        return oid


class _Handler(BaseHTTPRequestHandler):
    hub: LocalHub
    protocol_version = "HTTP/1.1"

    # Quiet by default; never echo headers (they carry the token).
    def log_message(self, format, *args):  # noqa: A002
        if getattr(self.server, "verbose", False):
            super().log_message(format, *args)

    # ---- helpers -----------------------------------------------------------------------------------

    def _body(self) -> bytes:
        # Read once and cache: a request body left unread would be parsed as the next request on this
        # keep-alive connection.
        if self._cached_body is None:
            length = int(self.headers.get("Content-Length") or 0)
            self._cached_body = self.rfile.read(length) if length else b""
        return self._cached_body

    def _send(self, status: int, payload=None, headers: dict | None = None, body: bytes | None = None):
        if payload is not None:
            body = json.dumps(payload).encode()
            headers = {"Content-Type": "application/json", **(headers or {})}
        body = body or b""
        self.send_response(status)
        for key, value in (headers or {}).items():
            self.send_header(key, str(value))
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)

    def _not_found(self, what: str):
        self._send(HTTPStatus.NOT_FOUND, {"error": f"{what} not found"}, headers={"X-Error-Code": "EntryNotFound"})

    def _route(self, routes):
        # One handler instance serves every request of a keep-alive connection: reset per request.
        self._cached_body = None
        path = unquote(urlsplit(self.path).path)
        try:
            for pattern, handler in routes:
                match = re.fullmatch(pattern, path)
                if match:
                    return handler(**match.groupdict())
            self._body()
            return self._not_found(path)
        except (KeyError, ValueError) as err:
            self._body()
            return self._send(HTTPStatus.BAD_REQUEST, {"error": f"bad request: {type(err).__name__}: {err}"})

    # ---- verbs -------------------------------------------------------------------------------------

    def do_POST(self):  # noqa: N802
        self._route([
            (r"/api/repos/create", self._create_repo),
            (r"/api/validate-yaml", self._validate_yaml),
            (rf"/api/models/{_REPO}/preupload/{_REV}", self._preupload),
            (rf"/{_REPO}\.git/info/lfs/objects/batch", self._lfs_batch),
            (rf"/api/models/{_REPO}/commit/{_REV}", self._commit),
            (rf"/api/models/{_REPO}/tag/{_REV}", self._tag),
        ])  # fmt: skip

    def do_PUT(self):  # noqa: N802
        self._route([(r"/\.lfs-upload/(?P<oid>[0-9a-f]{64})", self._lfs_put)])

    def do_GET(self):  # noqa: N802
        self._route([
            (rf"/api/models/{_REPO}/revision/{_REV}", self._repo_info),
            (rf"/api/models/{_REPO}", lambda repo: self._repo_info(repo, "main")),
            (rf"/api/models/{_REPO}/tree/{_REV}(?:/(?P<sub>.*))?", self._tree),
            (rf"/{_REPO}/resolve/{_REV}/(?P<file>.+)", self._resolve),
        ])  # fmt: skip

    do_HEAD = do_GET

    # ---- endpoints ---------------------------------------------------------------------------------

    def _create_repo(self):
        payload = json.loads(self._body() or b"{}")
        repo = f"{payload.get('organization') or 'user'}/{payload['name']}"
        self.hub.create(repo)
        self._send(HTTPStatus.OK, {"url": f"{self.server.url}/{repo}", "name": repo, "id": repo})

    def _validate_yaml(self):
        # The client checks a README's front matter before committing it; we accept what the Hub accepts
        # structurally (it parses as YAML) and report no warnings.
        self._body()
        self._send(HTTPStatus.OK, {"errors": [], "warnings": []})

    def _preupload(self, repo: str, rev: str):
        files = json.loads(self._body())["files"]
        modes = [
            {"path": f["path"], "uploadMode": "lfs" if f["size"] > LFS_THRESHOLD else "regular",
             "shouldIgnore": False, "oid": None}
            for f in files
        ]  # fmt: skip
        self._send(HTTPStatus.OK, {"files": modes, "commitOid": self.hub.head(repo)})

    def _lfs_batch(self, repo: str):
        request = json.loads(self._body())
        objects = []
        for obj in request["objects"]:
            entry = {"oid": obj["oid"], "size": obj["size"], "authenticated": True}
            if not (self.hub.root / ".lfs" / obj["oid"]).exists():
                entry["actions"] = {"upload": {"href": f"{self.server.url}/.lfs-upload/{obj['oid']}", "header": {}}}
            objects.append(entry)
        self._send(HTTPStatus.OK, {"transfer": "basic", "objects": objects},
                   headers={"Content-Type": "application/vnd.git-lfs+json"})  # fmt: skip

    def _lfs_put(self, oid: str):
        data = self._body()
        if hashlib.sha256(data).hexdigest() != oid:
            return self._send(HTTPStatus.BAD_REQUEST, {"error": "sha256 mismatch"})
        target = self.hub.root / ".lfs" / oid
        tmp = target.with_suffix(".partial")
        tmp.write_bytes(data)
        tmp.replace(target)
        self._send(HTTPStatus.OK, {})

    def _commit(self, repo: str, rev: str):
        if not self.hub.repo_dir(repo).is_dir():
            return self._not_found(f"repository {repo}")
        operations, summary = [], "commit"
        for line in self._body().decode().splitlines():
            if not line.strip():
                continue
            item = json.loads(line)
            key, value = item["key"], item["value"]
            if key == "header":
                summary = value.get("summary", summary)
            elif key == "file":
                operations.append({"kind": "file", "path": value["path"], "content": base64.b64decode(value["content"])})
            elif key == "lfsFile":
                if not (self.hub.root / ".lfs" / value["oid"]).exists():
                    return self._send(HTTPStatus.BAD_REQUEST, {"error": f"LFS object for {value['path']} missing"})
                operations.append({"kind": "lfs", "path": value["path"], "oid": value["oid"]})
            elif key in ("deletedFile", "deletedFolder"):
                operations.append({"kind": "delete", "path": value["path"]})
        oid = self.hub.commit(repo, operations, summary)
        self._send(HTTPStatus.OK, {"commitUrl": f"{self.server.url}/{repo}/commit/{oid}", "commitOid": oid,
                                   "pullRequestUrl": None})  # fmt: skip

    def _tag(self, repo: str, rev: str):
        self._body()
        self._send(HTTPStatus.OK, {})

    def _entry(self, repo: str, path: Path) -> dict:
        rel = path.relative_to(self.hub.repo_dir(repo)).as_posix()
        size = path.stat().st_size
        entry = {"type": "file", "path": rel, "size": size, "oid": _git_blob_oid(path)}
        if size > LFS_THRESHOLD:
            entry["lfs"] = {"oid": _sha256(path), "size": size, "pointerSize": 134}
        return entry

    def _repo_info(self, repo: str, rev: str):
        if not self.hub.repo_dir(repo).is_dir():
            return self._not_found(f"repository {repo}")
        siblings = [{"rfilename": p.relative_to(self.hub.repo_dir(repo)).as_posix()} for p in self.hub.files(repo)]
        self._send(HTTPStatus.OK, {"id": repo, "modelId": repo, "sha": self.hub.head(repo), "private": False,
                                   "siblings": siblings, "tags": [], "downloads": 0, "likes": 0})  # fmt: skip

    def _tree(self, repo: str, rev: str, sub: str | None = None):
        if not self.hub.repo_dir(repo).is_dir():
            return self._not_found(f"repository {repo}")
        prefix = (sub or "").strip("/")
        entries = [self._entry(repo, p) for p in self.hub.files(repo)]
        self._send(HTTPStatus.OK, [e for e in entries if e["path"].startswith(prefix)])

    def _resolve(self, repo: str, rev: str, file: str):
        base = self.hub.repo_dir(repo)
        path = base / file
        if not base.is_dir() or not path.is_file() or path.name.startswith(".commits"):
            return self._not_found(f"{repo}/{file}")
        headers = {"X-Repo-Commit": self.hub.head(repo), "Content-Type": "application/octet-stream"}
        if path.stat().st_size > LFS_THRESHOLD:
            headers["X-Linked-Etag"] = f'"{_sha256(path)}"'
            headers["X-Linked-Size"] = path.stat().st_size
        headers["ETag"] = f'"{_git_blob_oid(path)}"'
        body = path.read_bytes() if self.command == "GET" else b""
        if self.command == "HEAD":
            self.send_response(HTTPStatus.OK)
            for key, value in headers.items():
                self.send_header(key, str(value))
            self.send_header("Content-Length", str(path.stat().st_size))
            self.end_headers()
            return
        self._send(HTTPStatus.OK, headers=headers, body=body)


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def _git_blob_oid(path: Path) -> str:
    digest = hashlib.sha1(f"blob {path.stat().st_size}\0".encode())
    with path.open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


class LocalHubServer:
    """`with LocalHubServer(root) as hub: ...` serves on 127.0.0.1 in a background thread; `hub.url`."""

    def __init__(self, root: str | Path, port: int = 0, verbose: bool = False):
        self.hub = LocalHub(root)
        handler = type("Handler", (_Handler,), {"hub": self.hub})
        self.httpd = ThreadingHTTPServer(("127.0.0.1", port), handler)
        self.httpd.daemon_threads = True
        self.httpd.verbose = verbose
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}"
        self.httpd.url = self.url
        self.thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)

    def __enter__(self) -> LocalHubServer:
        self.thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", required=True, help="directory that stores the repositories")
    parser.add_argument("--port", type=int, default=8765)
    parser.add_argument("--verbose", action="store_true", help="log request lines (never headers)")
    args = parser.parse_args(argv)
    server = LocalHubServer(args.root, args.port, args.verbose)
    print(f"Local Hub serving {Path(args.root).resolve()} at {server.url}", flush=True)
    print(f"Use it with: export HF_ENDPOINT={server.url} HF_HUB_DISABLE_XET=1", flush=True)
    try:
        server.httpd.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.httpd.server_close()


if __name__ == "__main__":
    main()
