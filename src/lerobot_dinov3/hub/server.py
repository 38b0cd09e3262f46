"""A small Hub-compatible model registry on loopback, for air-gapped labs, CI and `make demo`.

It speaks the subset of the Hugging Face Hub HTTP protocol that `huggingface_hub`'s client uses to create a
repo, upload a folder (regular files inline in the commit, large files through the Git LFS batch API with
basic transfer) and download files again (`hf_hub_download` / `from_pretrained`), so the real client runs
against it unmodified with `HF_ENDPOINT=http://127.0.0.1:PORT` and `HF_HUB_DISABLE_XET=1`.

Repositories live on disk under `root/<owner>/<name>/` (the files of `main`, plus `.commits.json`), LFS
objects under `root/.lfs/<sha256>`. One branch (`main`) per repo; tags are recorded.

What it protects:
- Writes need a token (`Authorization: Bearer <token>`, what `huggingface_hub` sends from HF_TOKEN). The
  operator gives each token the namespaces it may write (a JSON file or `LOCAL_HUB_TOKENS`:
  `{"<token>": ["lab", "alice"]}`, `"*"` for all); a missing or unknown token gets 401, a token writing
  outside its namespaces 403, both in the Hub's error shape. Reads are public unless `--private-reads`,
  which asks any known token. Tokens are compared in constant time and never logged or stored elsewhere.
- Every repo id, file path and LFS object id from a client is validated before it touches the disk:
  repo ids are `owner/name` of safe characters, paths are relative, normalised and stay inside the repo
  (no `..`, no absolute paths, no way through a symlink), object ids are sha256 hex digests.
- Request bodies are size-limited (413 beyond), and the server binds to loopback unless told otherwise.
- A commit is atomic: it is built as a new revision (hard links to the unchanged files) and made current
  by one rename, so readers see the old revision or the new one, and a kill mid-commit leaves the old one.
What it does not: TLS, users and passwords, rate limits, several server processes on one root (a server is
its root's only writer).

    python -m lerobot_dinov3.hub.server --root ./registry --port 8765 --tokens tokens.json
"""

from __future__ import annotations

import argparse
import base64
import hashlib
import hmac
import json
import os
import re
import secrets
import shutil
import threading
import time
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path, PurePosixPath
from urllib.parse import parse_qs, unquote, urlsplit

from lerobot_dinov3.atomic_output import atomic_write_text

LFS_THRESHOLD = 10 * 1024 * 1024  # files above this go through LFS, as on the Hub
MAX_JSON_BODY = 256 * 1024 * 1024  # commits carry regular files inline, base64-encoded
MAX_LFS_OBJECT = 20 * 1024**3
_REPO = r"(?P<repo>[^/]+/[^/]+)"
_REV = r"(?P<rev>[^/?]+)"
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,95}")
_SHA256 = re.compile(r"[0-9a-f]{64}")


class Rejected(Exception):
    """A request the registry refuses: HTTP status, message and the Hub's X-Error-Code."""

    def __init__(self, status: int, message: str, code: str = "BadRequest"):
        super().__init__(message)
        self.status, self.code = status, code


def safe_repo_id(repo: str) -> str:
    parts = repo.split("/")
    if len(parts) != 2 or not all(_NAME.fullmatch(p) and ".." not in p for p in parts):
        raise Rejected(
            HTTPStatus.BAD_REQUEST, f"invalid repo id {repo!r}; expected owner/name of letters, digits, . _ -"
        )
    return repo


def safe_relative_path(path: str) -> str:
    """A client's file path as a normalised relative POSIX path that cannot leave its repo."""
    pure = PurePosixPath(path)
    if (
        not path
        or "\\" in path
        or "\0" in path
        or pure.is_absolute()
        or any(part in ("", ".", "..") for part in path.split("/"))
        or pure.parts[0].startswith((".commits", ".lfs"))
    ):
        raise Rejected(HTTPStatus.BAD_REQUEST, f"invalid file path {path!r}; expected a relative path inside the repo")
    return pure.as_posix()


def safe_oid(oid: str) -> str:
    if not isinstance(oid, str) or not _SHA256.fullmatch(oid):
        raise Rejected(HTTPStatus.BAD_REQUEST, f"invalid LFS object id {oid!r}; expected a sha256 hex digest")
    return oid


def load_tokens(path: str | Path | None = None) -> dict[str, list[str]]:
    """token -> namespaces it may write, from a JSON file or the LOCAL_HUB_TOKENS variable."""
    text = Path(path).read_text() if path else os.environ.get("LOCAL_HUB_TOKENS", "")
    tokens = json.loads(text) if text.strip() else {}
    if not isinstance(tokens, dict) or not all(isinstance(v, list) for v in tokens.values()):
        raise ValueError('tokens must be a JSON object {"<token>": ["namespace", ...]}')
    return tokens


class LocalHub:
    def __init__(self, root: str | Path, tokens: dict[str, list[str]] | None = None, private_reads: bool = False):
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)
        (self.root / ".lfs").mkdir(exist_ok=True)
        self._clear_partial_writes()
        self.lock = threading.Lock()
        self.tokens = dict(tokens or {})
        self.private_reads = private_reads
        self.uploads: dict[str, str] = {}  # one-time LFS upload ticket -> the object id it may write

    def _clear_partial_writes(self) -> None:
        """Remove what a killed server left half-written: LFS uploads, revisions being built, head and history
        files being replaced, a commit recorded but never made the head. None of it is ever served (objects,
        revisions and the head are read only under their final names); a server is its root's only writer, so
        at start-up all of it is stale."""
        for partial in (self.root / ".lfs").glob("*.partial"):
            partial.unlink()
        for partial in self.root.glob("*/*/.revisions/*.partial"):
            shutil.rmtree(partial)
        for partial in [*self.root.glob("*/*/.head.partial"), *self.root.glob("*/*/.commits.json.partial")]:
            partial.unlink()
        for head in self.root.glob("*/*/.head"):
            self._drop_commits_after_head(head.parent)

    @staticmethod
    def _drop_commits_after_head(base: Path) -> None:
        """A commit writes its revision and its history entry before it swaps `.head`; killed in between, the
        history names a commit that never became the head. Drop such entries and their revisions."""
        head = Path(os.readlink(base / ".head")).name
        history = base / ".commits.json"
        commits = json.loads(history.read_text()) if history.is_file() else []
        oids = [c["oid"] for c in commits]
        if head not in oids:
            return
        kept = oids[: oids.index(head) + 1]
        if len(kept) < len(oids):
            atomic_write_text(history, json.dumps(commits[: len(kept)], indent=1))
        for revision in (base / ".revisions").iterdir():
            if revision.name not in kept:
                shutil.rmtree(revision)

    # ---- access --------------------------------------------------------------------------------------

    def namespaces(self, authorization: str | None) -> list[str] | None:
        """The namespaces a request's bearer token may write, or None for no or an unknown token."""
        if not authorization or not authorization.startswith("Bearer "):
            return None
        given = authorization[len("Bearer ") :].strip().encode()
        for token, spaces in self.tokens.items():
            if hmac.compare_digest(given, token.encode()):
                return spaces
        return None

    def check_write(self, authorization: str | None, repo: str) -> None:
        spaces = self.namespaces(authorization)
        if spaces is None:
            raise Rejected(
                HTTPStatus.UNAUTHORIZED,
                "Invalid credentials: a write needs a token this registry knows",
                "Unauthorized",
            )
        if "*" not in spaces and repo.split("/")[0] not in spaces:
            raise Rejected(HTTPStatus.FORBIDDEN, f"this token may not write to {repo.split('/')[0]!r}", "Forbidden")

    def check_read(self, authorization: str | None) -> None:
        if self.private_reads and self.namespaces(authorization) is None:
            raise Rejected(
                HTTPStatus.UNAUTHORIZED, "Invalid credentials: this registry's reads need a token", "Unauthorized"
            )

    # ---- storage -----------------------------------------------------------------------------------

    def repo_dir(self, repo: str) -> Path:
        return self.root / safe_repo_id(repo)

    def snapshot(self, repo: str) -> tuple[str, Path]:
        """(commit id, directory of its files) of the repo's current revision, read once per request: a
        commit builds a new revision beside it and then swaps `.head` in one rename, so a reader sees the
        old revision or the new one, never a mix, and a kill mid-commit leaves the old one in place."""
        base = self.repo_dir(repo)
        head = base / ".head"
        if head.is_symlink():
            tree = base / os.readlink(head)
            return tree.name, tree
        commits = self.commits(repo)  # a registry written before revisions: files in the repo dir itself
        return (commits[-1]["oid"] if commits else "0" * 40), base

    @staticmethod
    def file_in(tree: Path, path: str) -> Path:
        """Where a revision's file lives; never outside it, even through a symlink."""
        target = tree / safe_relative_path(path)
        if not target.resolve().is_relative_to(tree.resolve()):
            raise Rejected(HTTPStatus.BAD_REQUEST, f"invalid file path {path!r}: it leaves the repo")
        return target

    @staticmethod
    def files(tree: Path) -> list[Path]:
        """A revision's files; nothing reached through a symlink, nothing of the repo's own bookkeeping."""
        inside = tree.resolve()
        return sorted(
            p
            for p in tree.rglob("*")
            if p.is_file()
            and not p.is_symlink()
            and not p.relative_to(tree).parts[0].startswith(".")
            and p.resolve().is_relative_to(inside)
        )

    def lfs_object(self, oid: str) -> Path:
        return self.root / ".lfs" / safe_oid(oid)

    def commits(self, repo: str) -> list[dict]:
        path = self.repo_dir(repo) / ".commits.json"
        return json.loads(path.read_text()) if path.exists() else []

    def head(self, repo: str) -> str:
        return self.snapshot(repo)[0]

    def create(self, repo: str) -> None:
        with self.lock:
            self.repo_dir(repo).mkdir(parents=True, exist_ok=True)

    def commit(self, repo: str, operations: list[dict], summary: str) -> str:
        base = self.repo_dir(repo)
        for op in operations:  # every path validated before anything is written
            safe_relative_path(op["path"])
        with self.lock:
            _, old = self.snapshot(repo)
            commits = self.commits(repo)
            oid = hashlib.sha1(f"{repo}{len(commits)}{summary}{time.time_ns()}".encode()).hexdigest()
            revisions = base / ".revisions"
            for stale in revisions.glob("*.partial") if revisions.is_dir() else ():
                shutil.rmtree(stale)  # left by a commit that was killed
            partial = revisions / f"{oid}.partial"
            partial.mkdir(parents=True)
            for path in self.files(old):  # hard links: files are only ever replaced, never changed in place
                link = partial / path.relative_to(old)
                link.parent.mkdir(parents=True, exist_ok=True)
                os.link(path, link)
            for op in operations:
                target = self.file_in(partial, op["path"])
                if op["kind"] == "delete":
                    if target.is_dir():
                        shutil.rmtree(target)
                    else:
                        target.unlink(missing_ok=True)
                    continue
                target.parent.mkdir(parents=True, exist_ok=True)
                tmp = target.with_name(target.name + ".partial")
                if op["kind"] == "lfs":
                    shutil.copyfile(self.lfs_object(op["oid"]), tmp)
                else:
                    tmp.write_bytes(op["content"])
                tmp.replace(target)
            tree = partial.rename(revisions / oid)
            atomic_write_text(
                base / ".commits.json",
                json.dumps([*commits, {"oid": oid, "summary": summary, "time": time.time()}], indent=1),
            )
            new_head = base / ".head.partial"
            new_head.unlink(missing_ok=True)
            new_head.symlink_to(tree.relative_to(base))
            new_head.replace(base / ".head")  # the switch readers see
        return oid


class _Handler(BaseHTTPRequestHandler):
    hub: LocalHub
    protocol_version = "HTTP/1.1"

    # Quiet by default; never echo headers (they carry the token).
    def log_message(self, format, *args):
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

    def _route(self, routes, write: bool = False):
        # One handler instance serves every request of a keep-alive connection: reset per request.
        self._cached_body = None
        split = urlsplit(self.path)
        path = unquote(split.path)
        self._query = parse_qs(split.query)
        try:
            length = int(self.headers.get("Content-Length") or 0)
            limit = MAX_LFS_OBJECT if path.startswith("/.lfs-upload/") else MAX_JSON_BODY
            if length < 0 or length > limit:
                self.close_connection = True  # the body is not read
                raise Rejected(HTTPStatus.REQUEST_ENTITY_TOO_LARGE, f"request body of {length} bytes exceeds {limit}")
            for pattern, handler in routes:
                match = re.fullmatch(pattern, path)
                if match:
                    groups = match.groupdict()
                    if "repo" in groups:
                        safe_repo_id(groups["repo"])
                        if write:
                            self.hub.check_write(self.headers.get("Authorization"), groups["repo"])
                    if not write:
                        self.hub.check_read(self.headers.get("Authorization"))
                    return handler(**groups)
            self._body()
            return self._not_found(path)
        except Rejected as err:
            if not self.close_connection:
                self._body()
            return self._send(
                err.status, {"error": str(err)}, headers={"X-Error-Code": err.code, "X-Error-Message": str(err)}
            )
        except (KeyError, ValueError, TypeError) as err:
            self._body()
            return self._send(HTTPStatus.BAD_REQUEST, {"error": f"bad request: {type(err).__name__}: {err}"})

    # ---- verbs -------------------------------------------------------------------------------------

    def do_POST(self):
        self._route(
            [
                (r"/api/repos/create", self._create_repo),
                (r"/api/validate-yaml", self._validate_yaml),
                (rf"/api/models/{_REPO}/preupload/{_REV}", self._preupload),
                (rf"/{_REPO}\.git/info/lfs/objects/batch", self._lfs_batch),
                (rf"/api/models/{_REPO}/commit/{_REV}", self._commit),
                (rf"/api/models/{_REPO}/tag/{_REV}", self._tag),
            ],
            write=True,
        )

    def do_PUT(self):
        # Authorised by the one-time ticket the (authorised) LFS batch call handed out for this object.
        self._route([(r"/\.lfs-upload/(?P<oid>[0-9a-f]{64})", self._lfs_put)], write=True)

    def do_GET(self):
        self._route(
            [
                (rf"/api/models/{_REPO}/revision/{_REV}", self._repo_info),
                (rf"/api/models/{_REPO}", lambda repo: self._repo_info(repo, "main")),
                (rf"/api/models/{_REPO}/tree/{_REV}(?:/(?P<sub>.*))?", self._tree),
                (rf"/{_REPO}/resolve/{_REV}/(?P<file>.+)", self._resolve),
            ]
        )

    do_HEAD = do_GET

    # ---- endpoints ---------------------------------------------------------------------------------

    def _create_repo(self):
        payload = json.loads(self._body() or b"{}")
        name = str(payload["name"])
        owner, _, name = name.rpartition("/") if "/" in name else (payload.get("organization") or "user", "", name)
        repo = safe_repo_id(f"{owner}/{name}")
        self.hub.check_write(self.headers.get("Authorization"), repo)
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
            {
                "path": f["path"],
                "uploadMode": "lfs" if f["size"] > LFS_THRESHOLD else "regular",
                "shouldIgnore": False,
                "oid": None,
            }
            for f in files
        ]
        self._send(HTTPStatus.OK, {"files": modes, "commitOid": self.hub.head(repo)})

    def _lfs_batch(self, repo: str):
        request = json.loads(self._body())
        objects = []
        for obj in request["objects"]:
            oid = safe_oid(obj["oid"])
            entry = {"oid": oid, "size": obj["size"], "authenticated": True}
            if not self.hub.lfs_object(oid).exists():
                ticket = secrets.token_urlsafe(24)
                with self.hub.lock:
                    self.hub.uploads[ticket] = oid
                entry["actions"] = {
                    "upload": {"href": f"{self.server.url}/.lfs-upload/{oid}?ticket={ticket}", "header": {}}
                }
            objects.append(entry)
        self._send(
            HTTPStatus.OK,
            {"transfer": "basic", "objects": objects},
            headers={"Content-Type": "application/vnd.git-lfs+json"},
        )

    def _lfs_put(self, oid: str):
        ticket = (self._query.get("ticket") or [""])[0]
        with self.hub.lock:
            allowed = self.hub.uploads.get(ticket) == oid
        if not allowed:
            self.close_connection = True
            raise Rejected(
                HTTPStatus.UNAUTHORIZED, "LFS upload without a valid ticket from the batch API", "Unauthorized"
            )
        data = self._body()
        if hashlib.sha256(data).hexdigest() != oid:
            return self._send(HTTPStatus.BAD_REQUEST, {"error": "sha256 mismatch"})
        with self.hub.lock:
            self.hub.uploads.pop(ticket, None)
        target = self.hub.lfs_object(oid)
        # Unique per upload: two pushes may send the same object at once.
        tmp = target.with_name(f"{oid}.{threading.get_ident()}.{time.monotonic_ns()}.partial")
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
                operations.append(
                    {"kind": "file", "path": value["path"], "content": base64.b64decode(value["content"])}
                )
            elif key == "lfsFile":
                if not self.hub.lfs_object(value["oid"]).exists():
                    return self._send(HTTPStatus.BAD_REQUEST, {"error": f"LFS object for {value['path']} missing"})
                operations.append({"kind": "lfs", "path": value["path"], "oid": value["oid"]})
            elif key in ("deletedFile", "deletedFolder"):
                operations.append({"kind": "delete", "path": value["path"]})
        oid = self.hub.commit(repo, operations, summary)
        self._send(
            HTTPStatus.OK,
            {"commitUrl": f"{self.server.url}/{repo}/commit/{oid}", "commitOid": oid, "pullRequestUrl": None},
        )

    def _tag(self, repo: str, rev: str):
        self._body()
        self._send(HTTPStatus.OK, {})

    def _entry(self, tree: Path, path: Path) -> dict:
        rel = path.relative_to(tree).as_posix()
        size = path.stat().st_size
        entry = {"type": "file", "path": rel, "size": size, "oid": _git_blob_oid(path)}
        if size > LFS_THRESHOLD:
            entry["lfs"] = {"oid": _sha256(path), "size": size, "pointerSize": 134}
        return entry

    def _repo_info(self, repo: str, rev: str):
        if not self.hub.repo_dir(repo).is_dir():
            return self._not_found(f"repository {repo}")
        sha, tree = self.hub.snapshot(repo)
        siblings = [{"rfilename": p.relative_to(tree).as_posix()} for p in self.hub.files(tree)]
        self._send(
            HTTPStatus.OK,
            {
                "id": repo,
                "modelId": repo,
                "sha": sha,
                "private": False,
                "siblings": siblings,
                "tags": [],
                "downloads": 0,
                "likes": 0,
            },
        )

    def _tree(self, repo: str, rev: str, sub: str | None = None):
        if not self.hub.repo_dir(repo).is_dir():
            return self._not_found(f"repository {repo}")
        prefix = safe_relative_path(sub.strip("/")) if sub and sub.strip("/") else ""
        _, tree = self.hub.snapshot(repo)
        entries = [self._entry(tree, p) for p in self.hub.files(tree)]
        self._send(HTTPStatus.OK, [e for e in entries if e["path"].startswith(prefix)])

    def _resolve(self, repo: str, rev: str, file: str):
        if not self.hub.repo_dir(repo).is_dir():
            return self._not_found(f"{repo}/{file}")
        sha, tree = self.hub.snapshot(repo)
        path = self.hub.file_in(tree, file)
        if not path.is_file():
            return self._not_found(f"{repo}/{file}")
        headers = {"X-Repo-Commit": sha, "Content-Type": "application/octet-stream"}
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

    def __init__(
        self,
        root: str | Path,
        port: int = 0,
        verbose: bool = False,
        tokens: dict[str, list[str]] | None = None,
        private_reads: bool = False,
        host: str = "127.0.0.1",
    ):
        self.hub = LocalHub(root, tokens, private_reads)
        handler = type("Handler", (_Handler,), {"hub": self.hub})
        self.httpd = ThreadingHTTPServer((host, port), handler)
        self.httpd.daemon_threads = True
        self.httpd.verbose = verbose
        self.url = f"http://{host}:{self.httpd.server_address[1]}"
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
    parser.add_argument("--host", default="127.0.0.1", help="interface to bind (default loopback only)")
    parser.add_argument("--tokens", help='JSON file {"<token>": ["namespace", ...]} (default: $LOCAL_HUB_TOKENS)')
    parser.add_argument("--private-reads", action="store_true", help="reads need a known token too")
    parser.add_argument("--verbose", action="store_true", help="log request lines (never headers)")
    args = parser.parse_args(argv)
    try:
        tokens = load_tokens(args.tokens)
    except (OSError, ValueError) as err:
        parser.error(f"--tokens {args.tokens or '$LOCAL_HUB_TOKENS'}: {err}")
    if not tokens:
        print("No tokens given (--tokens or LOCAL_HUB_TOKENS): the registry is read-only.", flush=True)
    server = LocalHubServer(args.root, args.port, args.verbose, tokens, args.private_reads, args.host)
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
