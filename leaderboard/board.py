"""A leaderboard folder: its results files, its pages, its lock.

Layout (the project's ``leaderboard/`` by default; ``--out`` / ``--leaderboard`` pick another)::

    results/<agent>.json   one results file per agent (results-v1), with its leaderboard status
    README.md              the tables (generated)
    index.html             the tables and the plots (generated, self-contained)
    replays/<agent>.rrd    one rerun replay per built-in agent (written by crazyland bench)
    .lock                  the file lock that serializes writers

A folder whose README.md or index.html was not rendered here (:meth:`Board.check_pages`, by the
pages' generated header) is not a board: nothing is written into it. Every change happens
under the lock: write the results file (temporary file, then rename),
then regenerate both pages from every results file on disk, so two concurrent submissions
both land and the pages always show every entry. Readers never see a half-written file.
"""

from __future__ import annotations

import sys
from contextlib import contextmanager
from pathlib import Path

from leaderboard import results, validate
from leaderboard.protocol import Protocol
from leaderboard.render import pages as render

DEFAULT_ROOT = Path(__file__).resolve().parent
#: the pages a board writes beside its results
PAGES = ("README.md", "index.html")
LOCK_TIMEOUT_S = 600.0


class LockTimeoutError(OSError):
    """The leaderboard's lock stayed held by another writer for too long."""


class ForeignPageError(ValueError):
    """A README.md or index.html in the folder that is not a page of a board: rebuilding the
    pages would replace a file someone else wrote.
    """


class EntryExistsError(ValueError):
    """A submission under a name that already has an entry (``--replace`` replaces it)."""


class Board:
    def __init__(self, root: str | Path, protocol: Protocol):
        self.root = Path(root)
        self.protocol = protocol

    @property
    def results_dir(self) -> Path:
        return self.root / "results"

    @property
    def replays_dir(self) -> Path:
        return self.root / "replays"

    def path_for(self, agent: str) -> Path:
        return self.results_dir / f"{agent}.json"

    @contextmanager
    def lock(self):
        """Hold the board's writer lock; says so on stderr when it has to wait for it."""
        from filelock import FileLock, Timeout

        self.root.mkdir(parents=True, exist_ok=True)
        path = self.root / ".lock"
        lock = FileLock(str(path))
        try:
            lock.acquire(timeout=0)
        except Timeout:
            print(
                f"crazyland: waiting for the leaderboard lock {path} (another writer holds it)",
                file=sys.stderr,
                flush=True,
            )
            try:
                lock.acquire(timeout=LOCK_TIMEOUT_S)
            except Timeout:
                raise LockTimeoutError(
                    f"{path}: another writer has held the leaderboard lock "
                    f"for more than {LOCK_TIMEOUT_S:.0f} s"
                ) from None
        try:
            yield
        finally:
            lock.release()

    # ---- reading ----
    def check_pages(self) -> None:
        """Refuses a folder whose README.md or index.html was not rendered by
        :mod:`leaderboard.render.pages` (its header, :func:`~leaderboard.render.pages.rendered`),
        before anything is written: a ForeignPageError naming the file. A folder without them
        (new) and a board's own pages pass.
        """
        for name in PAGES:
            path = self.root / name
            if not (path.exists() or path.is_symlink()):
                continue
            try:
                with path.open("rb") as f:
                    opening = f.read(render.SIGNATURE_BYTES).decode("utf-8", errors="replace")
            except OSError:
                opening = ""
            if not render.rendered(name, opening):
                raise ForeignPageError(
                    f"{path}: not a leaderboard page written by crazyland (it would be "
                    f"replaced), so {self.root} is not a leaderboard folder; give an empty or "
                    "new folder, or move the file away"
                )

    def entries(self) -> tuple[list[dict], list[tuple[str, str]]]:
        """(entries of this board's protocol, [(file, why it is not shown)] for the others)."""
        shown, excluded = [], []
        for p in sorted(self.results_dir.glob("*.json")):
            try:
                doc = results.load(p)
            except results.ResultsError as e:
                excluded.append((p.name, f"unreadable ({e})"))
                continue
            missing = _protocol_missing(doc)
            if missing:
                excluded.append((p.name, f"unreadable ({missing})"))
                continue
            name = doc["protocol"]["name"]
            if name != self.protocol.name or doc["protocol"].get("sha256") != self.protocol.sha256:
                excluded.append(
                    (
                        p.name,
                        f"made under protocol {name} "
                        f"({str(doc['protocol'].get('sha256'))[:12]}), not "
                        f"{self.protocol.name} ({self.protocol.sha256[:12]})",
                    )
                )
                continue
            broken = _not_renderable(doc)
            if broken:
                excluded.append((p.name, f"not a valid results file ({broken})"))
                continue
            shown.append(doc)
        return shown, excluded

    def replays(self) -> dict[str, str]:
        if not self.replays_dir.is_dir():
            return {}
        return {p.stem: f"replays/{p.name}" for p in sorted(self.replays_dir.glob("*.rrd"))}

    # ---- writing (call with the lock held) ----
    def render(self, *new: dict) -> tuple[str, str]:
        """Both pages from the entries on disk (with each ``new`` entry in place of its
        namesake).
        """
        shown, excluded = self.entries()
        files = {self.path_for(d["agent"]["name"]).name for d in new}
        shown = [d for d in shown if self.path_for(d["agent"]["name"]).name not in files]
        shown += new
        excluded = [(f, w) for f, w in excluded if f not in files]
        return (
            render.readme(self.protocol, shown, excluded),
            render.html(self.protocol, shown, excluded, self.replays()),
        )

    def rebuild(self, *new: dict) -> None:
        """Writes the ``new`` entries (none: only the pages) and both pages
        (:meth:`check_pages` first).
        """
        self.check_pages()
        readme, page = self.render(*new)  # everything computed before anything is written
        for doc in new:
            results.write(self.path_for(doc["agent"]["name"]), doc)
        results.write_text(self.root / "README.md", readme)
        results.write_text(self.root / "index.html", page)

    def put(self, doc: dict, replace: bool = True) -> Path:
        """Write an entry and regenerate the pages (the caller holds :meth:`lock`)."""
        path = self.path_for(doc["agent"]["name"])
        if path.exists() and not replace:
            raise EntryExistsError(
                f"the leaderboard already has an entry {doc['agent']['name']!r}"
                f" ({path}); --replace replaces it"
            )
        self.rebuild(doc)
        return path


#: what the pages read of an entry beyond the schema's required fields
RENDERED_FIELDS = ("summaries", "aggregate")


def _not_renderable(doc: dict) -> str:
    """Why an entry of this board's protocol cannot be shown ("" when it can): the first
    schema problem (:func:`leaderboard.validate.check_schema`, with its JSON path), or a field
    the pages read that is absent.
    """
    try:
        validate.check_schema(doc)
    except results.ResultsError as e:
        return str(e)
    missing = [k for k in RENDERED_FIELDS if k not in doc]
    return f"no {' or '.join(repr(k) for k in missing)}" if missing else ""


def _protocol_missing(doc) -> str:
    """What a results document lacks to be sorted by protocol ("" when nothing)."""
    if not isinstance(doc, dict):
        return f"a JSON {type(doc).__name__}, not an object"
    if "protocol" not in doc:
        return "no 'protocol' field"
    if not isinstance(doc["protocol"], dict):
        return "'protocol' is not an object"
    if not isinstance(doc["protocol"].get("name"), str):
        return "no 'protocol.name' string"
    return ""
