"""Hostile input: every bad input ends in a DiffikError (or MemoryError), never a crash, hang or NaN."""
