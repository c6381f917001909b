"""The walking study (``study.py``) and its replays."""
