"""tsunamisph: 3D tsunami run-up simulation of real towns with stabilized ISPH.

Stages (the same names as modules, CLI sub-commands and output folders):
``prepare`` (GIS -> geometry -> model), ``run``, ``post``, ``render``.
"""

__version__ = "0.1.0"
