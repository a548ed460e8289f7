"""Diagram builders (``Make*``, ``Add*``), scenarios, the ``airhockey`` command (``cli.py``) and,
in ``harness/``, the evaluation harness."""
