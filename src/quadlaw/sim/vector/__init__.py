"""The struct-of-arrays batch kernel: 16 vehicles per block, flown side by side in the CPU's
vector registers (two 512-bit registers a field), for the plain flights it covers (:func:`.kernel.covers`); every other flight
flies on the scalar kernel (``sim/_kernel.py``), the reference it is tested against.

* :mod:`.block`: the block's fields, declared once (one flat array, lane innermost);
* :mod:`.stages`: plant (RK4 stage of eq. (7)), trig of the state, disturbance, monitor,
  metrics, one lane at a time, inlined into loops over the lanes;
* :mod:`.so3_plant`: the SO(3) plant's RK4 stages, renormalisation and Euler view;
* :mod:`.se3`: the se3 family's control sample;
* :mod:`.kernel`: the block loop, the threads, the dispatch test;
* :mod:`.schedule`: few blocks shared evenly between threads, a block split in time;
* :mod:`.trig`: branch-free sin, cos, asin, atan2 that vectorize; :mod:`.blend`: one select;
* :mod:`.probes`: each stage compiled alone, for reading its machine code.
"""
