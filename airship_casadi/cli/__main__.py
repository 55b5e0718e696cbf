from . import entry

__all__: list[str] = []

entry()
