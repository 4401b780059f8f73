"""Post-processing of the laboratory's HDF5 products (never imports YADE).

Modules: :mod:`units` (one units table), :mod:`schema` (the HDF5 contract),
:mod:`h5md` (writer and validating reader), :mod:`conventions` (signs and the
paper's p, q), and the analysis modules built on them.
"""
