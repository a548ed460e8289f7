"""Gymnasium environments and training entry points."""
