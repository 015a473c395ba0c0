"""fuzzyrled: a fuzzy-logic toolkit (YAML rulesets, compiled vectorised inference)."""

from __future__ import annotations

__version__ = "0.1.0"
