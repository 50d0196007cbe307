"""The paired messy/tidy scene dataset: generation, on-disk shards, and a PyTorch reader."""
