"""The command line: :mod:`kinmodels.cli.main` (the group), one module per command,
:mod:`kinmodels.cli.common` (what they share)."""


def run() -> None:
    """The ``kinmodels`` executable (and ``python -m kinmodels``): the command group of
    :mod:`kinmodels.cli.main` as a process of its own. The garbage collector is off while
    the command's modules are imported: they make some 10^5 objects that live as long as the
    process, and each collection would walk them all again (measured on the PUMA job of
    benchmarks/bench_startup.py, medians of 9 interleaved rounds: the whole ``calibrate``
    process 0.393 s against 0.413 s). The command turns it on
    (:func:`kinmodels.cli.main.command`)."""
    import gc

    gc.disable()
    from kinmodels.cli.main import run as run_main

    run_main()
