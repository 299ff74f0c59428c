"""The one paper style every figure of the package is drawn in: sizes, fonts and line widths
for a one-column (3.5 in) and a two-column (7.16 in) journal figure, one colour and marker
per controller and one colour per failure cause (Okabe-Ito, colour-blind safe), the
typeset symbols, and the small helpers every figure shares (a percentage axis that stops at
100 %, the corner note of a quick figure).

A figure function draws inside :func:`paper_style` (fonts and widths are fixed when an
artist is made) and makes its figure with :func:`paper_figure`, whose constrained layout
keeps titles, labels and outside legends apart. ``robustwalk.figure_check`` holds every
figure to the rules this style promises."""

from __future__ import annotations

import contextlib
import functools

from robustwalk.simulator.outcomes import FailureCause

#: a journal's column widths (in): one column and the full page width of a two-column page
ONE_COLUMN_IN = 3.5
TWO_COLUMN_IN = 7.16
WIDTHS_IN = {"one": ONE_COLUMN_IN, "two": TWO_COLUMN_IN}
#: the PNG's resolution (dots per inch); the PDF is vector
PNG_DPI = 300
#: the type sizes (pt): body text, tick labels and legends, a figure's title, a corner note
FONT_PT, SMALL_PT, TITLE_PT, NOTE_PT = 8.0, 7.0, 8.5, 6.0
RC = {
    "font.size": FONT_PT, "axes.titlesize": FONT_PT, "axes.labelsize": FONT_PT,
    "xtick.labelsize": SMALL_PT, "ytick.labelsize": SMALL_PT, "legend.fontsize": SMALL_PT,
    "legend.title_fontsize": SMALL_PT, "figure.titlesize": TITLE_PT,
    "legend.frameon": False, "legend.handlelength": 1.6, "legend.borderaxespad": 0.3,
    "lines.linewidth": 1.0, "lines.markersize": 4.0, "axes.linewidth": 0.6,
    "xtick.major.width": 0.6, "ytick.major.width": 0.6, "patch.linewidth": 0.5,
    "errorbar.capsize": 2.5, "axes.titlelocation": "left",
    "mathtext.fontset": "dejavusans", "pdf.fonttype": 42, "savefig.dpi": PNG_DPI,
    "figure.dpi": 100,
}

# Okabe & Ito (2008), the eight colours told apart with every common colour-vision deficiency
BLACK, ORANGE, SKY, GREEN, YELLOW, BLUE, VERMILLION, PURPLE = (
    "#000000", "#E69F00", "#56B4E9", "#009E73", "#F0E442", "#0072B2", "#D55E00", "#CC79A7")
GREY = "#7F7F7F"

#: a controller's colour and marker in every figure (markers tell them apart in grey print)
CONTROLLER_COLOURS = {"rw": BLACK, "rw+outer": BLUE, "rw+outer+re": ORANGE, "fsm": PURPLE,
                      "rw+outer+fsm": GREEN}
CONTROLLER_MARKERS = {"rw": "o", "rw+outer": "s", "rw+outer+re": "^", "fsm": "D",
                      "rw+outer+fsm": "v"}
_SPARE = (SKY, VERMILLION, YELLOW, GREY)


def controller_colour(name: str) -> str:
    """``name``'s colour; a controller outside the table gets a spare one, always the same."""
    if name in CONTROLLER_COLOURS:
        return CONTROLLER_COLOURS[name]
    return _SPARE[sum(map(ord, name)) % len(_SPARE)]


def controller_marker(name: str) -> str:
    return CONTROLLER_MARKERS.get(name, "P")


#: a failure cause as a figure names it, and its colour
CAUSE_LABELS = {FailureCause.FALLING_BACK: "falling back", FailureCause.TRIPPING: "tripping",
                FailureCause.SLIPPING: "slipping", FailureCause.STALLED: "stalled",
                FailureCause.NUMERICAL: "numerical", FailureCause.OTHER: "other"}
CAUSE_COLOURS = {FailureCause.FALLING_BACK: BLUE, FailureCause.TRIPPING: VERMILLION,
                 FailureCause.SLIPPING: GREEN, FailureCause.STALLED: PURPLE,
                 FailureCause.NUMERICAL: BLACK, FailureCause.OTHER: ORANGE}
#: the parts of the robot in a stick figure, the same in the walk strips and the courses
PART_COLOURS = {"torso": BLACK, "stance leg": BLUE, "swing leg": VERMILLION, "ground": GREY,
                "swing-toe path": PURPLE}
#: the controller's modes (Figs. 6.7, 7.2) in words
MODE_NAMES = {"RW": "regular walking", "SD": "step-down", "SU": "step-up",
              "RE": "rapid elevation", "RL": "rapid lowering", "RC": "recovery step",
              "SD->RW": "step-down to regular walking"}
#: the typeset symbols (App. H): the regulated output, the inputs, the bounds
SYMBOLS = {"eta": r"$\eta$", "u_1": r"$u_1$", "u_2": r"$u_2$", "gamma": r"$\gamma$",
           "gamma_min": r"$\gamma_{\min}$", "nu": r"$\nu$", "q_T": r"$q_T$", "s": r"$s$",
           "w": r"$w$", "y": r"$y$", "lambda": r"$\lambda$"}


@contextlib.contextmanager
def paper_style():
    """Matplotlib on the Agg backend with the paper's fonts and widths (:data:`RC`)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    with plt.rc_context(RC):
        yield plt


def in_paper_style(draw):
    """Decorator: ``draw`` runs inside :func:`paper_style`."""
    @functools.wraps(draw)
    def wrapped(*args, **kw):
        with paper_style():
            return draw(*args, **kw)
    return wrapped


def paper_figure(width: str = "one", height_in: float | None = None):
    """A figure one (``"one"``) or two (``"two"``) columns wide, ``height_in`` tall (default:
    3/4 of the width, at most 4.5 in), with constrained layout."""
    if width not in WIDTHS_IN:
        raise ValueError(f"width must be one of {sorted(WIDTHS_IN)}, not {width!r}")
    import matplotlib.pyplot as plt

    w = WIDTHS_IN[width]
    h = height_in if height_in is not None else min(0.75 * w, 4.5)
    fig = plt.figure(figsize=(w, h), layout="constrained")
    fig.get_layout_engine().set(h_pad=0.03, w_pad=0.03, hspace=0.03, wspace=0.03)
    return fig


def percent_axis(ax, top: float, axis: str = "y", headroom: float = 1.12) -> float:
    """A percentage axis from 0 to ``headroom`` times ``top`` (at least 5 %), never past 100,
    and 100 itself once past 90 (a top tick of 100 rather than a bare 95); returns its upper
    limit."""
    limit = min(100.0, max(5.0, headroom * float(top)))
    limit = 100.0 if limit > 90.0 else limit
    (ax.set_ylim if axis == "y" else ax.set_xlim)(0.0, limit)
    return limit


def plural(n: int, word: str, many: str | None = None) -> str:
    """``"1 terrain"``, ``"2 terrains"``."""
    return f"{n} {word if n == 1 else (many or word + 's')}"


def mark_quick(fig, what: str) -> None:
    """The corner note of a quick figure (``studies.figures --quick``): "quick: ``what``",
    upright along the right edge from the bottom corner, in a strip the layout leaves free
    (titles and legends outside the axes are centred on the figure, so only the right edge
    is free at every size)."""
    fig.text(0.999, 0.004, f"quick: {what}", ha="right", va="bottom", rotation=90,
             fontsize=NOTE_PT, color=GREY)
    engine = fig.get_layout_engine()
    if engine is not None and hasattr(engine, "set"):
        strip = 1.7 * NOTE_PT / 72.0 / fig.get_figwidth()
        engine.set(rect=(0.0, 0.0, 1.0 - strip, 1.0))
