"""Demonstrations of the V2X framework: :mod:`.world` (a synthetic crossing whose objects the
synthetic OBUs report) and :mod:`.v2x_demo` (``v2x_demo``: RSU and OBUs on their own masters over
a lossy relay)."""
