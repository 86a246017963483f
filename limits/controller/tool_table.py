"""The exported machine's tool table (``tool.tbl``), which ``powerhead nc`` reads by default."""

#: A tool table in LinuxCNC's format: T1 is the bare spindle (the gauge point), T2 an example;
#: lengths (Z) and diameters (D) in mm.
TOOL_TABLE = """T1 P1 Z0.000000 D0.000000 ;no tool: the spindle's gauge point
T2 P2 Z50.000000 D10.000000 ;example: a 50 mm tool
"""
