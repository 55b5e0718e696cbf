"""The cases' entries in the registries (:mod:`airship_casadi.registry`): the package's own
plug-in, declared in ``pyproject.toml`` under the entry-point group ``airship_casadi.plugins``
and loaded by the registries on their first lookup.

Every entry is registered by its ``"module:attribute"`` path, so loading this module imports
nothing heavy.
"""

__all__: list[str] = []
