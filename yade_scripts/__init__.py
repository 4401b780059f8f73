"""YADE side of the laboratory: packing generators and the DEM stages.

Modules that import YADE do so through :func:`yade_scripts.yadeenv.import_yade`, so
they run as a library under Debian's ``/usr/bin/python3`` (no XML-RPC port, no
prompt) and unchanged under ``yade -n -x`` or ``yade-batch``.
"""
