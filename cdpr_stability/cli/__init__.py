"""The top layer: the ``cdpr-stability`` commands and the launcher that starts the nodes as processes."""
