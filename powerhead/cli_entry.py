"""``python -m powerhead.cli_entry``: the console script, for tests and environments without it."""

from powerhead.cli import run

if __name__ == "__main__":
    run()
