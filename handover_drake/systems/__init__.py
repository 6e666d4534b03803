"""Drake systems of the toolbox: one ``LeafSystem`` per module."""
