"""The SO(3) plant's routing boundary: a 10 s fl-pd flight of N = 1, 2, 3 vehicles (crazyflie,
the 0.2 Hz circle) on the scalar and on the vector kernel, with the full log and without,
interleaved, medians of 5 (``benchmarks/vector_crossover.py`` does the same for the Euler plant).

    python benchmarks/so3_crossover.py
"""
import time, statistics, quadlaw
from quadlaw.sim.vector import routing
from quadlaw.references import Circle
p = quadlaw.preset("crazyflie")
def f(n, vec, d=10.0, log=1):
    routing.ENABLED = vec; routing.MIN_VEHICLES = 1
    quadlaw.simulate(p, "fl-pd", Circle(radius=1.0, frequency=0.2), duration=d, n_vehicles=n, plant="so3", save_every=log)
for n in (1, 2, 3):
    for v in (False, True): f(n, v, 0.01)
    res = {}
    for log in (1, 0):
        t = {False: [], True: []}
        for _ in range(5):
            for v in (False, True):
                t0 = time.perf_counter(); f(n, v, 10.0, log); t[v].append(time.perf_counter() - t0)
        res[log] = statistics.median(t[False]) / statistics.median(t[True])
    print(f"N={n}: vector speed-up full log {res[1]:.2f}x, no log {res[0]:.2f}x")
