"""The solid bodies: the skirt's and the barrel's compliance, their deformation, the asperity
contact between them and the coupled film-contact-deformation solve.

- ``contact``: Johnson's wavy contact law and ploughing friction, and the contact's loads;
- ``compliance``: compliance matrices from the finite-element model or imported;
- ``deformation``: the influence sums; ``kernels``: their Taichi kernel;
- ``coupling``: the coupled solve; ``tolerances``: its settings, with their reasons.
"""
