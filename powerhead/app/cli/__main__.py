"""``python -m powerhead.app.cli``: the console script, for tests and environments without it."""

from powerhead.app.cli import run

if __name__ == "__main__":
    run()
