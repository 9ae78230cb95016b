"""Scene overrides that several tools share."""

#: Scene overrides that keep each engine's top-wall loading physical: a kinematic wall driving
#: pymunk's jammed rigid bed gives the solver's forces, not the material's (docs/engines.md,
#: docs/loading-modes.md), so the studies and the demo load pymunk through the spring platen.
PHYSICAL_LOADING = {"ball": {}, "pymunk": {"platen.mode": "spring"}}
