"""One-off studies of the data layer and the tracker (see README.md)."""
