"""sttlog: flight logs of skid-to-turn UAVs turned into answers.

Inside sttlog everything is in the paper's frame: x north, y east, heading psi
measured from x toward y (clockwise seen from above), SI units and radians.
"""

__version__ = "0.1.0"
