"""Batch studies and figures (App. H.4-H.5, Chs. V-VII): may import anything."""
