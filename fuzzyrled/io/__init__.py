"""Reading and writing rulesets in YAML and foreign formats."""
