"""Integrity of a completed run's results file: the manifest records its name, size and
SHA-256 (:func:`results_integrity`), and :func:`check_integrity` (``ocsim report``) says when the
file on disk is not that one any more."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

__all__ = ["results_integrity", "check_integrity"]


def results_integrity(path) -> dict:
    """What the manifest of a completed run records of its results file: name, size [bytes]
    and SHA-256, so that a file changed or damaged afterwards is recognised."""
    path = Path(path)
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return {"name": path.name, "bytes": path.stat().st_size, "sha256": h.hexdigest()}


def check_integrity(run_dir) -> str:
    """``""`` when the results file of ``run_dir`` is the one its manifest recorded (or the
    manifest records none: a run that did not complete, or an older ocsim); else what differs."""
    run_dir = Path(run_dir)
    recorded = json.loads((run_dir / "manifest.json").read_text()).get("results_file")
    if not recorded:
        return ""
    path = run_dir / recorded["name"]
    if not path.exists():
        return f"`{path}` is missing (the manifest records a completed run)"
    now = results_integrity(path)
    if now != recorded:
        return (f"`{path}` is not the file the run wrote ({now['bytes']} bytes, the manifest "
                f"records {recorded['bytes']}; SHA-256 differs): changed or damaged since")
    return ""
