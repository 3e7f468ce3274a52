"""Point methods: Jacobi, red-black Gauss-Seidel and SOR (paper Eq. 3-4)."""

from .registry import Method, register

register(Method("jacobi", (1, 1), jacobi=True, relaxed=False, growth=2.0,
                description="Jacobi, two buffers"))
register(Method("gs", (1, 1), relaxed=False, growth=2.0,
                description="red-black Gauss-Seidel"))
register(Method("sor", (1, 1),
                description="red-black SOR, Eq. (4)"))
