"""The ball engine: the BALL soft-contact law (Cundall-Strack) in a compiled kernel."""

from crushbed.engines.ball.engine import BallEngine

__all__ = ["BallEngine"]
