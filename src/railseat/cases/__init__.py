"""Case studies: published data and the recipes that reproduce them."""
