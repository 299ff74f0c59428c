"""robustwalk: models, controllers and simulator of the compliant biped MABEL."""
