"""Explicit group methods: 1x2 EGSOR and the paper's 2x2 Four Point-EGSOR (Eq. 5-8).

Both are red-black over blocks; each block solves its free cells exactly
(``stencil.block_table``) and over-relaxes them together.
"""

from .registry import Method, register

register(Method("egsor", (1, 2),
                description="two-point explicit group SOR, 1x2 blocks"))
register(Method("4egsor", (2, 2),
                description="Four Point-EGSOR, 2x2 blocks, Eq. (8)"))
