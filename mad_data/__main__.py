"""``python -m mad_data`` and the ``mad-data`` console script (:func:`main`)."""


def main() -> None:
    """A plain ``ingest`` or ``inspect`` runs (and exits) before typer is imported; everything
    else goes to the typer app."""
    from mad_data.cli_single import run_argv

    run_argv()
    from mad_data.cli import main as typer_main

    typer_main()


if __name__ == "__main__":
    main()
