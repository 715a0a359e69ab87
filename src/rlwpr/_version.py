"""The library's version and that of its model file format (a leaf module: any module,
including those the package ``__init__`` imports, can import it at the top)."""

__version__ = "0.2.0"

#: ``format`` and ``format_version`` of a model file (rlwpr.io; rlwpr.SSGPR's too).
MODEL_FORMAT = "rlwpr-model"
MODEL_FORMAT_VERSION = 2
