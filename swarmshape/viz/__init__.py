"""Figures (matplotlib is imported only when a figure is drawn)."""
