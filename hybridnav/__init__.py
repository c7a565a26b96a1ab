"""hybridnav: the hybrid navigation architecture of Low, Leow & Ang (2002), reproduced.

Importing the package is cheap on purpose: heavy libraries load where they are used.
"""

__version__ = "0.1.0"
