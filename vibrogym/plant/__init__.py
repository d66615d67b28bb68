"""Plant parts around the trough: the hopper inlet's reservoir (``hopper``)."""
