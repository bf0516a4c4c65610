r"""Tutorial 2: Betti numbers, and why the coefficient field matters.

The k-th Betti number ``b_k`` counts the independent k-dimensional "holes": ``b_0`` components,
``b_1`` independent loops that bound nothing, ``b_2`` enclosed cavities. It is the dimension of
the homology ``ker boundary(k) / im boundary(k+1)``, and it depends on the numbers we allow as
coefficients. ``SimplicialComplex.betti_numbers(field=p)`` asks gudhi for it over the prime
field Z/p.

For orientable surfaces (sphere, torus) every field gives the same answer. A non-orientable
surface has *torsion*: on the Klein bottle one loop bounds nothing, yet twice that loop bounds
the whole surface (``H_1(K; Z) = Z + Z/2``). Over Z/2, where 2 = 0, the surface itself is a
cycle (orientations do not matter) and the loop is a hole: ``[1, 2, 1]``. Over Z/3, as over the
reals, we may divide by 2, so the loop bounds and the surface is no cycle: ``[1, 1, 0]``. The
Euler characteristic ``chi = V - E + F = b_0 - b_1 + b_2`` is the same over every field.
Harmonic fields see the *real* Betti numbers: on a closed orientable surface of genus g there are
``b_1 = 2g`` of them (tutorials 3-6).

Run: ``python docs/tutorials/t02_betti_fields.py``
"""

from dec import SimplicialComplex
from dec import primitives as P

surfaces = {
    "sphere": P.icosphere(2),
    "torus": P.torus(),
    "Klein bottle": P.klein_bottle(),
    "projective plane": P.projective_plane(),
}
expected = {                    # (Betti over Z/2, Betti over Z/3)
    "sphere": ([1, 0, 1], [1, 0, 1]),
    "torus": ([1, 2, 1], [1, 2, 1]),
    "Klein bottle": ([1, 2, 1], [1, 1, 0]),
    "projective plane": ([1, 1, 1], [1, 0, 0]),
}

print(f"{'surface':18} {'V, E, F':>15} {'chi':>4} {'orientable':>10}  {'Z/2':10} {'Z/3':10}")
for name, (V, F) in surfaces.items():
    sc = SimplicialComplex(F, points=V)
    b2, b3 = sc.betti_numbers(field=2), sc.betti_numbers(field=3)
    chi = sc.euler_characteristic()
    counts = ", ".join(map(str, sc.counts))
    print(f"{name:18} {counts:>15} {chi:>4} {sc.is_orientable!s:>10}  {b2!s:10} {b3!s:10}")
    assert (b2, b3) == expected[name], (name, b2, b3)
    # the Euler characteristic does not depend on the field
    assert chi == b2[0] - b2[1] + b2[2] == b3[0] - b3[1] + b3[2]

# genus of the orientable ones: b_1 = 2g, chi = 2 - 2g
torus = SimplicialComplex(surfaces["torus"][1])
print("torus genus:", torus.genus())
assert torus.genus() == 1
V, F = P.genus_surface(2)
g2 = SimplicialComplex(F, points=V)
print("genus-2 surface: Betti", g2.betti_numbers(), "genus", g2.genus())
assert g2.betti_numbers() == [1, 4, 1] and g2.genus() == 2
print("RESULT t02: Klein bottle Z/2 [1, 2, 1], Z/3 [1, 1, 0]")
