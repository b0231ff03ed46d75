"""The one rule for every folder this program writes (``run``, ``compare``,
``campaign``, ``tune``): a user's files are never touched.

A folder is *ours* when it holds a manifest (a JSON file with a
``program`` and the ``files`` this program wrote into it). Then:

- a missing ``out`` or an empty folder is used as is;
- an existing folder of ours needs ``force`` (replace it) or, for verbs
  that have it, ``resume`` (add to it);
- ``force`` replaces only a folder of ours holding nothing but the files
  its manifest lists;
- anything else (a plain file, a symlink, a folder of the user's, a
  folder of ours with files added, the working directory or a folder
  holding it) raises :class:`OutputFolderError` and nothing is changed.

Files are written atomically (a hidden temporary sibling renamed into
place) with the usual modes: 0666 less the umask (0644 under umask 022),
folders 0777 less the umask.
"""

import dataclasses
import json
import os
import tempfile
from pathlib import Path


class OutputFolderError(FileExistsError):
    """``out`` cannot be written or replaced; the message says why and what
    to do. Nothing was changed."""


@dataclasses.dataclass(frozen=True)
class FolderKind:
    """What marks a folder as written by one verb of this program."""
    manifest: str
    """the manifest's file name"""
    program: str
    """the manifest's ``program`` value"""
    noun: str
    """how messages name the folder"""


RUN_FOLDER = FolderKind("rsdac_drake_results.json", "rsdac-drake results",
                        "results folder")
"""``run`` and ``compare``."""

CAMPAIGN_FOLDER = FolderKind("campaign-manifest.json",
                             "rsdac-drake campaign results",
                             "campaign results folder")
"""``campaign``."""

TUNE_FOLDER = FolderKind("tune-manifest.json", "rsdac-drake tune results",
                         "tune results folder")
"""``tune``."""


def read_manifest(folder: Path, kind: FolderKind):
    """The folder's manifest as a dict, or None if it has none of ``kind``
    (a campaign manifest from before ``files`` were listed has its
    ``files`` as None)."""
    try:
        manifest = json.loads((Path(folder) / kind.manifest).read_text(
            encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(manifest, dict) or manifest.get(
            "program", manifest.get("kind")) != kind.program:
        return None
    files = manifest.get("files")
    if files is not None and not (isinstance(files, list) and all(
            isinstance(f, str) for f in files)):
        return None
    return manifest


def relative_files(folder: Path) -> list[str]:
    """Every file under ``folder``, as sorted relative paths."""
    folder = Path(folder)
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*")
                  if not p.is_dir())


def _is_our_temporary(name: str, listed: set) -> bool:
    """A hidden temporary file an atomic write of a listed file left behind
    (``.runs.csv.abc123``) after a crash."""
    base = Path(name).name
    return base.startswith(".") and any(
        base.startswith(f".{Path(f).name}.") for f in listed)


def check_output_folder(out, force: bool, *, kind: FolderKind = RUN_FOLDER,
                        resume: bool = False) -> Path:
    """Checks that ``out`` can be written (call it before running
    anything); returns it as an absolute path.

    A missing ``out`` or an empty folder is fine. An existing folder of
    ``kind`` needs ``force`` (it will be replaced) or ``resume`` (files are
    only added); ``force`` is refused unless the folder holds nothing but
    the files its manifest lists. Anything else raises
    :class:`OutputFolderError` and nothing is touched.
    """
    given = out
    out = Path(os.path.abspath(Path(out).expanduser()))
    if resume and force:
        raise OutputFolderError("--resume and --force exclude each other")
    if not out.exists() and not out.is_symlink():
        return out
    if not out.is_dir() or out.is_symlink():
        raise OutputFolderError(
            f"--out {given}: {out} exists and is not a folder; it is left "
            "alone (even with --force): choose another --out")
    cwd = Path(os.getcwd()).resolve()
    if out.resolve() == cwd or out.resolve() in cwd.parents or \
            out.parent == out:
        raise OutputFolderError(
            f"--out {given}: {out} is the working directory or holds it; "
            "results go into a folder of their own: give a new folder, "
            "e.g. --out results/mine")
    if not any(out.iterdir()):
        return out  # an empty folder: nothing to lose
    manifest = read_manifest(out, kind)
    if manifest is None:
        raise OutputFolderError(
            f"--out {given}: {out} exists and is not a {kind.noun} "
            f"written by rsdac-drake (it has no {kind.manifest}); it is left "
            "alone (even with --force): choose another --out, or move it "
            "away yourself")
    if resume:
        return out  # resuming only adds files
    if manifest.get("files") is None:
        raise OutputFolderError(
            f"--out {given}: the {kind.noun} {out} was written by an older "
            "rsdac-drake that did not list its files, so --force cannot "
            "tell its files from yours; it is left alone: move it away "
            "yourself, or choose another --out")
    listed = set(manifest["files"]) | {kind.manifest}
    extra = [f for f in relative_files(out)
             if f not in listed and not _is_our_temporary(f, listed)]
    if extra:
        shown = ", ".join(extra[:5]) + (", ..." if len(extra) > 5 else "")
        raise OutputFolderError(
            f"--out {given}: the {kind.noun} {out} holds files "
            f"rsdac-drake did not write ({shown}); it is left alone (even "
            "with --force): move them out, or choose another --out")
    if not force:
        raise OutputFolderError(
            f"{kind.noun} {out} exists; choose another --out or pass "
            "--force to replace it" + (
                " (or --resume to finish it)" if kind in (CAMPAIGN_FOLDER,
                                                         TUNE_FOLDER)
                else ""))
    return out


def remove_our_files(out: Path, kind: FolderKind) -> None:
    """Deletes the files the manifest of ``out`` lists (and the manifest,
    and our temporaries, and folders left empty), after
    :func:`check_output_folder` has passed with ``force``: nothing else is
    there, and should anything have appeared since, it stays."""
    out = Path(out)
    manifest = read_manifest(out, kind)
    if manifest is None or manifest.get("files") is None:
        raise OutputFolderError(f"{out}: not a {kind.noun} this program "
                                "wrote; nothing was removed")
    listed = set(manifest["files"])
    for name in relative_files(out):
        if name in listed or _is_our_temporary(name, listed | {
                kind.manifest}):
            (out / name).unlink()
    (out / kind.manifest).unlink()
    for folder in sorted((p for p in out.rglob("*") if p.is_dir()),
                         key=lambda p: len(p.parts), reverse=True):
        if not any(folder.iterdir()):
            folder.rmdir()


def umask() -> int:
    """The process's umask (read without changing it for longer than the
    call)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def set_usual_modes(folder: Path) -> None:
    """mkdtemp / mkstemp make 0700 / 0600; give ``folder`` and everything
    under it the usual modes (0777 / 0666 less the umask)."""
    mask = umask()
    folder = Path(folder)
    folder.chmod(0o777 & ~mask)
    for path in folder.rglob("*"):
        path.chmod((0o777 if path.is_dir() else 0o666) & ~mask)


def atomic_write(path: Path, write) -> None:
    """Calls ``write(tmp)`` on a hidden temporary sibling of ``path``, gives
    it mode 0666 less the umask and renames it to ``path``."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_text(path: Path, text: str) -> None:
    """Writes ``text`` (UTF-8) to ``path`` atomically."""
    atomic_write(path, lambda tmp: Path(tmp).write_text(text,
                                                        encoding="utf-8"))


def write_manifest(out: Path, kind: FolderKind, files, **fields) -> None:
    """Writes (atomically) the manifest of ``out``: ``program``, ``fields``
    and the sorted ``files``."""
    atomic_text(Path(out) / kind.manifest, json.dumps(
        {"program": kind.program, **fields, "files": sorted(set(files))},
        indent=2) + "\n")


def register_files(out: Path, kind: FolderKind, names) -> None:
    """Adds ``names`` (relative paths this program just wrote into ``out``)
    to its manifest's ``files``."""
    out = Path(out)
    manifest = read_manifest(out, kind)
    if manifest is None:
        raise OutputFolderError(f"{out}: has no {kind.manifest}; cannot "
                                "record the files written there")
    if manifest.get("files") is None:
        return  # an older folder: its files stay unknown (never --force'd)
    fields = {k: v for k, v in manifest.items()
              if k not in ("program", "files")}
    write_manifest(out, kind, set(manifest["files"]) | {str(n) for n in names},
                   **fields)
