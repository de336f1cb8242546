"""The documents that cross a stage boundary, one module each (docs/formats.md).

Each module holds its schema string, frozen dataclasses with the units in their docstrings,
``read(path)`` that checks the whole document and reports every problem in one line (an
:class:`~egg.contracts.audit.Audit`), ``write(path, doc)`` (atomic), and a builder that makes the
document the real writer makes. Every stage reads and writes through them.

    design     egg.design/1      egg layout      -> simulate, fab, deploy
"""
