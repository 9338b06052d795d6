"""The scenes the suite shares, as flat `make_scene` parameters, each named for what it is.

One definition per scene, so that two test files that mean the same shell build the same one (and
the same compiled programs: a program is traced once per scene structure, not per file).

- `SECTION_52`: the paper's Section 5.2 shell (Ro = 1.1, Pbar = -0.001, Vbar = 0.8, Gv = 0.5,
  Gent J_m = 20, beta = 0.1, the paper convention), `egjax.SECTION_52`'s parameters.
- `DEFAULT`: the command line's default scene (`egjax.DEFAULT_SCENE`: Ro = 2, Gv = 0.2, Vbar = 0.1,
  beta = 0.5, consistent).
- `THICK`: the thick mechanical Gent shell of the reproduction report (Ro = 2, Pbar = -0.001,
  Gv = 0.2, J_m = 20): every mode bifurcates, 0.40981 at m = 8; the inner start meets poles.
- `THICK_NH`: the same shell, neo-Hookean and unloaded (Pbar = 0): the search's safety rules and
  the padding of mode axes.
"""

import egjax

SECTION_52 = dict(egjax.SECTION_52.params)
DEFAULT = dict(egjax.DEFAULT_SCENE.params)
THICK = dict(Ro=2.0, P=-0.001, V=0.0, Gv=0.2, Jm=20.0)
THICK_NH = dict(Ro=2.0, P=0.0, V=0.0, Gv=0.2, Jm=None)
