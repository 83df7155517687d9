"""Figures the same bytes every time, drawn without touching the user's home folder.

Shared by the evaluator's and the report's figures: matplotlib's object API on the Agg canvas (no
pyplot, no global state), PNG and PDF without creation date or software stamp, and matplotlib's
font cache kept out of the home folder (:func:`private_matplotlib_config`).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

#: PNG and PDF, each without the metadata that would change its bytes from run to run
FORMATS = (("png", {"Software": None}), ("pdf", {"CreationDate": None, "Producer": None, "Creator": None}))


def private_matplotlib_config() -> str:
    """Point ``MPLCONFIGDIR`` (matplotlib's font cache and config) at a folder of this user under
    the temporary folder, unless the user has set it, so that drawing writes nothing under the
    home folder. Call before matplotlib is first imported; returns the folder in use."""
    current = os.environ.get("MPLCONFIGDIR")
    if current:
        return current
    folder = Path(tempfile.gettempdir()) / f"mad-data-matplotlib-{os.getuid() if hasattr(os, 'getuid') else 'user'}"
    try:
        folder.mkdir(mode=0o700, exist_ok=True)
        info = folder.lstat()
        private = (
            folder.is_dir() and not folder.is_symlink() and (not hasattr(os, "getuid") or info.st_uid == os.getuid())
        )
    except OSError:
        private = False
    if not private:  # someone else's or a link: a fresh folder of our own
        folder = Path(tempfile.mkdtemp(prefix="mad-data-matplotlib-"))
    os.environ["MPLCONFIGDIR"] = str(folder)
    return str(folder)


def new_figure(width: float, height: float) -> Any:
    private_matplotlib_config()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(width, height), dpi=100)
    FigureCanvasAgg(figure)
    return figure


def save_figure(figure: Any, folder: Path, name: str, dpi: int) -> list[Path]:
    """``folder/name.png`` and ``folder/name.pdf``; returns their paths."""
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for extension, metadata in FORMATS:
        path = folder / f"{name}.{extension}"
        figure.savefig(path, format=extension, metadata=metadata, dpi=dpi)
        written.append(path)
    return written
