"""Rendering a diagram's system graph with graphviz's ``dot``."""

import shutil
import subprocess
from pathlib import Path


class GraphvizMissing(RuntimeError):
    pass


def RenderDiagram(diagram, out: Path, max_depth: int = 1) -> Path:
    """Writes the system graph of ``diagram`` to ``out``; the format follows the suffix.

    ``.dot`` writes graphviz source; ``.svg``, ``.png`` and ``.pdf`` are rendered by ``dot``.
    """
    out = Path(out)
    source = diagram.GetGraphvizString(max_depth=max_depth)
    fmt = out.suffix.lstrip(".").lower()
    if fmt == "dot":
        out.write_text(source)
        return out
    if fmt not in ("svg", "png", "pdf"):
        raise ValueError(f"unsupported graph format {out.suffix!r}: use .svg, .png, .pdf or .dot")
    dot = shutil.which("dot")
    if dot is None:
        raise GraphvizMissing(
            "graphviz's `dot` is not installed; `make setup` installs it (apt-get install graphviz), "
            "or write graphviz source with --out graph.dot"
        )
    subprocess.run([dot, f"-T{fmt}", "-o", str(out)], input=source.encode(), check=True)
    return out
