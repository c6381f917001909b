"""The speed study (``study.py``)."""
