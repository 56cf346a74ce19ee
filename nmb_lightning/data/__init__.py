"""Dataset layer: preprocessing into a versioned cache, name embeddings, the DataModule."""
