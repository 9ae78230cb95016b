"""crushbed: two-dimensional beds of breaking discs (Drlik 1987, after Cundall's BALL).

Importing crushbed points numba's on-disk cache of the compiled kernels at a user cache folder
(`crushbed.cache.folder()`), never into the installed package: pip does not own files written
there, so a later install into the same environment would leave them behind, and a
`crushbed/` folder of cache files alone in site-packages shadows an editable install.
"""

from crushbed import cache as _cache

_cache.use_user_cache()
