"""Built-in controller families: the registry (``base.py``) and one module per family.

* ``cascade.py``: the cascade shared by ``fl`` (``fl.py``, exact feedback linearization,
  eqs. 10-11) and ``small-angle`` (``small_angle.py``, the paper's PID baseline);
* ``se3.py``: geometric tracking on SE(3).

Every family's gains vector is :data:`~quadlaw.control.families.base.HEADER` followed by its
own block, declared by name in its module.
"""

from __future__ import annotations

from . import cascade, se3
from .base import FAMILIES, FAMILY_EXTERNAL, HEADER, Family

__all__ = ["FAMILIES", "FAMILY_EXTERNAL", "HEADER", "Family", "cascade", "se3"]
