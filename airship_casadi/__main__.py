"""``python -m airship_casadi``: the ``airship-casadi`` command."""

from .cli import entry

__all__: list[str] = []

if __name__ == "__main__":
    entry()
