"""The index page of ``studies.figures``: one self-contained HTML page that shows every figure
made, with its caption, the command and the data that produced it, and what the layout check
(``robustwalk.figure_check``) found in it, so a reader sees the whole set at once."""

from __future__ import annotations

import html
import os
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Entry:
    """One figure of the index: its PNG and PDF (paths relative to the index), its caption,
    the command that makes it alone, its data files (relative paths) and its layout defects."""
    png: str
    pdf: str
    caption: str
    command: str
    data: tuple = ()
    defects: tuple = field(default_factory=tuple)


def _link(path: str) -> str:
    p = html.escape(path)
    return f'<a href="{p}">{p}</a>'


def index_html(entries: list[Entry], *, title: str, made_by: str, failed: list[dict]) -> str:
    """The page's HTML: a header with the command that made the set (``made_by``) and the
    groups that failed, then each figure (image, caption, command, data, check)."""
    parts = [
        "<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{html.escape(title)}</title>",
        "<style>body{font-family:sans-serif;max-width:60em;margin:2em auto;line-height:1.4}"
        "figure{margin:2em 0;border-top:1px solid #ccc;padding-top:1em}"
        "img{max-width:100%;height:auto}code{background:#f4f4f4;padding:0 .2em}"
        ".bad{color:#D55E00}.ok{color:#009E73}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
        f"<p>Made by <code>{html.escape(made_by)}</code>: {len(entries)} figures, each as a "
        "300 dpi PNG (shown) and a vector PDF.</p>"]
    if failed:
        parts.append("<p class=\"bad\">Groups that failed: " + "; ".join(
            html.escape(f"{d['figure']}: {d['error']}") for d in failed) + "</p>")
    parts.append("<ol>" + "".join(
        f'<li><a href="#{html.escape(e.png)}">{html.escape(e.png)}</a></li>' for e in entries)
        + "</ol>")
    for e in entries:
        check = ('<span class="ok">no layout defect</span>' if not e.defects else
                 '<span class="bad">layout defects: ' + "; ".join(html.escape(d)
                                                                  for d in e.defects)
                 + "</span>")
        data = ", ".join(_link(d) for d in e.data) or "none"
        parts.append(
            f'<figure id="{html.escape(e.png)}"><img src="{html.escape(e.png)}" '
            f'alt="{html.escape(e.caption)}"><figcaption><p>{html.escape(e.caption)}</p>'
            f"<p>Files: {_link(e.png)}, {_link(e.pdf)}. Data: {data}.</p>"
            f"<p>Alone: <code>{html.escape(e.command)}</code></p><p>{check}</p>"
            "</figcaption></figure>")
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def relative(path, root) -> str:
    """``path`` relative to ``root``, with forward slashes (for the page's links)."""
    return os.path.relpath(path, root).replace(os.sep, "/")
