"""Closed-form IK, one package with the same small interface per family.

:mod:`.family` (the interface and a detected family), :mod:`.detect` (which family fits,
proven by FK), :mod:`.opw` and :mod:`.ur` (the families: derivation, forward, numpy
reference inverse), :mod:`.kernels`, :mod:`.opw_kernel`, :mod:`.ur_kernel` (compiled), and
:mod:`.solver` (the solver registered as ``"analytic"``).
"""
