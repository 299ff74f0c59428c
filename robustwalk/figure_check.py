"""The layout rules every figure is held to, read off the renderer (``layout_defects``).

A figure passes when, drawn:

* no two texts overlap (titles, axis and tick labels, annotations, legends; a legend counts
  as one box) and no text leaves the figure;
* no legend covers a plotted point: a line's vertices and the path between them, a
  scatter's markers, an error bar, a bar;
* every axis that shows numeric tick labels has a label, and the label ends with its unit in
  parentheses (``(deg)``, ``(%)``, ``(1)`` for a pure number); categorical axes (controller
  names, modes) need none;
* a percentage axis stops at 100 %;
* the titles of the panels of one row sit at one height.

Each defect is one line of text naming the artists, so a failing test says what to fix."""

from __future__ import annotations

import re

import numpy as np

#: overlaps and excursions smaller than this (px at the figure's dpi) are not defects: text
#: extents are measured to the pixel
TOLERANCE_PX = 0.5
#: a line's path is sampled this often (px) between its vertices when tested under a legend
PATH_STEP_PX = 2.0
_UNIT = re.compile(r"\((?:[^()]|\([^()]*\))+\)\s*$")


def has_unit(label: str) -> bool:
    """Whether an axis label ends with a unit in parentheses."""
    return bool(_UNIT.search(label))


def _numeric(text: str) -> bool:
    t = text.replace("\u2212", "-").replace("$", "").replace("\\mathdefault", "")
    t = t.replace("{", "").replace("}", "").replace("%", "").replace(",", "").strip()
    if "^" in t:
        return True
    try:
        float(t)
    except ValueError:
        return False
    return True


def _all_figures(fig):
    yield fig
    for sub in getattr(fig, "subfigs", []):
        yield from _all_figures(sub)


def _name(text: str) -> str:
    one = " ".join(text.split())
    return repr(one if len(one) <= 40 else one[:37] + "...")


def _visible_ticklabels(axis):
    lo, hi = sorted(axis.get_view_interval())
    span = max(hi - lo, 1e-300)
    out = []
    for tick, loc in zip(axis.get_major_ticks(), axis.get_majorticklocs()):
        if not (lo - 1e-9 * span <= loc <= hi + 1e-9 * span):
            continue
        for label in (tick.label1, tick.label2):
            if label.get_visible() and label.get_text().strip():
                out.append(label)
    return out


def _texts(fig, renderer) -> list[tuple[str, object]]:
    """(description, display bbox) of every visible, non-empty text outside legends."""
    found = []

    def add(where, text):
        if text is not None and text.get_visible() and text.get_text().strip():
            found.append((f"{where} {_name(text.get_text())}", text.get_window_extent(renderer)))

    for f in _all_figures(fig):
        for t in f.texts:
            add("figure text", t)
    for ax in fig.get_axes():
        if not ax.get_visible():
            continue
        for t in (ax.title, ax._left_title, ax._right_title):
            add("title", t)
        for t in ax.texts:
            add("text", t)
        if ax.axison:
            for axis, which in ((ax.xaxis, "x"), (ax.yaxis, "y")):
                if not axis.get_visible():
                    continue
                add(f"{which} label", axis.label)
                add(f"{which} offset", axis.get_offset_text())
                for t in _visible_ticklabels(axis):
                    add(f"{which} tick", t)
    return found


def _legends(fig) -> list:
    out = []
    for f in _all_figures(fig):
        out += [leg for leg in f.legends if leg.get_visible()]
    for ax in fig.get_axes():
        leg = ax.get_legend()
        if leg is not None and leg.get_visible() and ax.get_visible():
            out.append(leg)
    return out


def _legend_name(leg) -> str:
    labels = [t.get_text() for t in leg.get_texts()]
    return f"legend {_name(', '.join(labels))}"


def _overlap(a, b) -> bool:
    return (min(a.x1, b.x1) - max(a.x0, b.x0) > TOLERANCE_PX
            and min(a.y1, b.y1) - max(a.y0, b.y0) > TOLERANCE_PX)


def _inside(box, outer) -> bool:
    return (box.x0 >= outer.x0 - TOLERANCE_PX and box.y0 >= outer.y0 - TOLERANCE_PX
            and box.x1 <= outer.x1 + TOLERANCE_PX and box.y1 <= outer.y1 + TOLERANCE_PX)


def _densify(xy: np.ndarray, joined: bool) -> np.ndarray:
    if not joined or len(xy) < 2:
        return xy
    pieces = [xy[:1]]
    for a, b in zip(xy[:-1], xy[1:]):
        n = int(min(np.hypot(*(b - a)) // PATH_STEP_PX, 2000))
        pieces.append(a + np.outer(np.arange(1, n + 2) / (n + 1), b - a))
    return np.vstack(pieces)


def _data_points(ax) -> list[tuple[str, np.ndarray]]:
    """(description, display points) of what ``ax`` plots in data coordinates."""
    from matplotlib.collections import LineCollection, PathCollection
    from matplotlib.patches import Rectangle

    out = []
    data = ax.transData

    def in_data(artist) -> bool:
        return artist.get_visible() and artist.get_transform().contains_branch(data)

    for line in ax.get_lines():
        if not in_data(line):
            continue
        xy = np.column_stack([np.asarray(line.get_xdata(), float),
                              np.asarray(line.get_ydata(), float)])
        xy = xy[np.all(np.isfinite(xy), axis=1)]
        if len(xy):
            joined = line.get_linestyle() not in ("None", "none", "", " ")
            out.append((f"line {_name(line.get_label())}", _densify(data.transform(xy), joined)))
    for coll in ax.collections:
        if not coll.get_visible():
            continue
        if isinstance(coll, PathCollection) and len(coll.get_offsets()):
            pts = coll.get_offset_transform().transform(np.asarray(coll.get_offsets(), float))
            out.append((f"markers {_name(coll.get_label())}", pts))
        elif isinstance(coll, LineCollection) and coll.get_transform().contains_branch(data):
            for seg in coll.get_segments():
                if len(seg):
                    out.append((f"segments {_name(coll.get_label())}",
                                _densify(data.transform(np.asarray(seg, float)), True)))
    for cont in ax.containers:
        for patch in getattr(cont, "patches", []):
            if isinstance(patch, Rectangle) and patch.get_visible() and patch.get_height():
                x0, y0 = patch.get_x(), patch.get_y()
                corners = np.array([[x0, y0], [x0 + patch.get_width(), y0],
                                    [x0 + patch.get_width(), y0 + patch.get_height()],
                                    [x0, y0 + patch.get_height()], [x0, y0]])
                out.append((f"bar {_name(cont.get_label() or '')}",
                            _densify(data.transform(corners), True)))
    return out


def _title_rows(fig, renderer) -> list[str]:
    rows: dict[float, list] = {}
    for ax in fig.get_axes():
        title = ax.title if ax.title.get_text().strip() else ax._left_title
        if ax.get_visible() and title.get_text().strip():
            rows.setdefault(round(ax.get_position().y1, 3), []).append(
                (title, title.get_window_extent(renderer)))
    out = []
    for members in rows.values():
        heights = [box.y0 for _, box in members]
        if len(members) > 1 and max(heights) - min(heights) > 1.0:
            out.append("titles of one row at different heights: "
                       + ", ".join(_name(t.get_text()) for t, _ in members))
    return out


def layout_defects(fig) -> list[str]:
    """Every breach of the module's rules in ``fig`` (drawn here), one line each; [] if none."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    frame = fig.bbox
    defects = []
    texts = _texts(fig, renderer)
    legends = [(_legend_name(leg), leg.get_window_extent(renderer), leg) for leg in _legends(fig)]
    boxes = texts + [(name, box) for name, box, _ in legends]
    for name, box in boxes:
        if not _inside(box, frame):
            defects.append(f"{name} leaves the figure")
    for i, (name_a, a) in enumerate(boxes):
        for name_b, b in boxes[i + 1:]:
            if _overlap(a, b):
                defects.append(f"{name_a} overlaps {name_b}")
    for leg_name, box, _ in legends:
        inner = box.padded(-TOLERANCE_PX)
        for ax in fig.get_axes():
            if not ax.get_visible():
                continue
            clip = ax.bbox
            for what, pts in _data_points(ax):
                seen = ((pts[:, 0] >= clip.x0) & (pts[:, 0] <= clip.x1)
                        & (pts[:, 1] >= clip.y0) & (pts[:, 1] <= clip.y1))
                under = ((pts[:, 0] > inner.x0) & (pts[:, 0] < inner.x1)
                         & (pts[:, 1] > inner.y0) & (pts[:, 1] < inner.y1))
                if np.any(seen & under):
                    defects.append(f"{leg_name} covers {what}")
                    break
    for ax in fig.get_axes():
        if not (ax.get_visible() and ax.axison):
            continue
        for axis, which in ((ax.xaxis, "x"), (ax.yaxis, "y")):
            ticks = [t.get_text() for t in _visible_ticklabels(axis)] if axis.get_visible() else []
            if not ticks or not all(_numeric(t) for t in ticks):
                continue
            label = axis.label.get_text().strip() if axis.label.get_visible() else ""
            where = f"{which} axis of {_name(ax.get_title() or ax.get_ylabel() or '(untitled)')}"
            if not label:
                defects.append(f"{where} has no label")
            elif not has_unit(label):
                defects.append(f"{which} label {_name(label)} has no unit")
            if "(%)" in label and max(axis.get_view_interval()) > 100.0 + 1e-9:
                defects.append(f"{which} label {_name(label)}: the axis runs to "
                               f"{max(axis.get_view_interval()):.0f} %")
    return defects + _title_rows(fig, renderer)
