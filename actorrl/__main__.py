"""``python -m actorrl`` and the ``actorrl`` console script.

The command line needs the ``cli`` extra (typer and rich); without it this prints how to
install it instead of a traceback.
"""

from __future__ import annotations

import sys

CLI_MODULES = ("typer", "rich", "click")


def main() -> None:
    """Run the ``actorrl`` command line."""
    try:
        from actorrl.cli import app
    except ModuleNotFoundError as exc:
        if (exc.name or "").partition(".")[0] not in CLI_MODULES:
            raise
        sys.exit(f"error: the actorrl command line needs the 'cli' extra ({exc.name} is "
                 "not installed): pip install 'actorrl[cli]'")
    app(prog_name="actorrl")


if __name__ == "__main__":
    main()
