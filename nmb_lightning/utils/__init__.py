"""Small helpers shared by every layer (file system, errors)."""
