"""The studio: a local web editor of rulesets (``fuzzyrled studio``).

The server (:mod:`fuzzyrled.studio.server`, Starlette) serves the page (``static/``) and a JSON
API over the library: load, validate, evaluate a surface and the rule viewer, diff, save, and a
replay of the arm with the edited planner. Nothing is imported here: the web framework is an
optional dependency (``pip install "fuzzyrled[studio]"``).
"""
