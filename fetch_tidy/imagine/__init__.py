"""Goal imagination: networks and losses that turn a messy scene into the image of its tidy twin."""
