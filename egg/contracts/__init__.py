"""The documents that cross a stage boundary, one module each (docs/formats.md).

Each module holds its schema string, frozen dataclasses with the units in their docstrings,
``read(path)`` that checks the whole document and reports every problem in one line (an
:class:`~egg.contracts.audit.Audit`), ``write(path, doc)`` (atomic), and a builder that makes the
document the real writer makes. Every stage reads and writes through them.

    module      schema               written by                  read by
    design      egg.design/1         egg layout                  simulate, fab, deploy
    modules     egg.modules/1        egg layout --split          users
    check       egg.check/1          egg check --json            users
    sim         egg.sim/1            egg simulate                deploy check, users
    scaling     egg.scaling/1        egg scale                   users
    fabjob      egg.fab/1            egg fab                     egg machine
    vectorjob   egg.vectorjob/1      egg fab                     egg machine
    journal     egg.streamjournal/1  egg machine stream          egg machine stream --resume
    camera      egg.camera/1         egg deploy calibrate        deploy check, watch
    tags        egg.tags/1           egg deploy tags             deploy check
                egg.board/1          egg deploy board            deploy calibrate
    report      egg.deploy/1         egg deploy check            users, the crew

``audit`` (the collector) and ``document`` (loading, file references) are shared by all.
"""
