"""One module per resource: ``systems`` (built-in systems and their derivations)."""
