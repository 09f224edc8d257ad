"""Configuration: the schema machinery (``schema``) and the node's parameter groups built from it (``groups``)."""
