"""MJCF models of the swimmers (unicycle, three-link fish); filled by a later issue."""
