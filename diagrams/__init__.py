"""Diagram builders (``Make*``), scenarios and the command-line entry point."""
