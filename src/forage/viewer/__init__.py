"""Seeing a recorded run: the HTML replay (``forage view``) and what it shares with the video and
the figures (the run's timelines and the palette)."""

from .page import replay_html, write_replay

__all__ = ["replay_html", "write_replay"]
