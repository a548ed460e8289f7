"""Model files (SDFormat) and scenario YAMLs; a package only so that they install with the code."""
