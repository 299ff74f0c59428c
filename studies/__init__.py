"""Batch studies and figures (App. H.4-H.5, Chs. V-VII): may import anything."""

# ``python -m studies...``: Ctrl-C while the command is still importing is one line and exit
# 130 (robustwalk's start-up handler; importing the package installs it only under -m).
import robustwalk as _robustwalk  # noqa: E402,F401
