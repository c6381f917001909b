"""The emergence study (``study.py``)."""
