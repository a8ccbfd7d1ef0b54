"""What commands of different ages do to the formation: an independent model (pure Python, no
enclose code) of configs/fig2-example1.toml under Controller 1 in world terms, where agent i's
command at tick k answers the truth of tick k - age(k, i), as in a realtime run.

usage: python3 bench/scripts/realtime_ages_model.py [same1|agent0_2|rand12|rand1to5|rand_late]

Prints gamma_minus (eq. 15) at the start and the end, and s_o at the end and the start.
Measured 2026-12-21: same1 (every command a tick old) 1.0e-17; rand12 (one in ten two ticks
old) 5.1e-8; rand_late (the same, in the last second only) 9.5e-8; rand1to5 (ages 1 to 5 at
random) 9.9e-7; agent0_2 (agent 0 always a tick behind the others) 1.9e-5, s_o 0.97011 ->
0.96942. The monitor's realtime formation floor (monitor/src/tolerance.rs) is set from this.
"""

import math
import random
import sys

PATTERN = [(-1.0, -1.0), (0.0, -1.0), (1.0, -1.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0), (-1.0, 1.0), (-1.0, 0.0)]
INITIAL = [(-0.678, -1.957), (0.038, -1.103), (1.129, -0.471), (-0.327, 0.259), (-0.646, 0.785),
           (-1.102, 0.532), (-1.866, -0.304), (-1.033, -1.249)]
K, DT, STEPS = 1.0, 0.01, 2000

pat = [complex(*p) for p in PATTERN]
mean = sum(pat) / len(pat)
c = [p - mean for p in pat]
n = len(c)
N = n + 1
c_s = 2 * N * sum(abs(x) ** 2 for x in c)


def target(k):
    t = k * DT
    return complex(-0.4 + 0.1 * t + 1.0 * math.sin(0.5 * t), -0.3 + 0.5 * math.sin(0.8 * t))


def z_of(q):
    """z = P + i P_perp (eq. 8) with the pattern centred."""
    mq = sum(q) / n
    return 2 * N * sum((qi - mq) * ci.conjugate() for qi, ci in zip(q, c))


def gamma_minus(q):
    w = z_of(q) / c_s
    e = [qi - w * ci for qi, ci in zip(q, c)]
    me = sum(e) / n
    return n * sum(abs(x - me) ** 2 for x in e)


def run(age):
    history = [[complex(*p) for p in INITIAL]]
    for k in range(STEPS):
        q = history[k]
        nxt = list(q)
        for i in range(n):
            j = max(0, k - age(k, i))
            qj = history[j]
            u = K * (target(j) - qj[i] + (z_of(qj) / c_s) * c[i])
            nxt[i] = q[i] + DT * u
        history.append(nxt)
    first, last = history[0], history[-1]
    return gamma_minus(first), gamma_minus(last), abs(z_of(last)) / c_s, abs(z_of(first)) / c_s


AGES = {
    "same1": lambda k, i: 1,
    "agent0_2": lambda k, i: 2 if i == 0 else 1,
    "rand12": lambda k, i: random.choice([1] * 9 + [2]),
    "rand1to5": lambda k, i: random.randint(1, 5),
    "rand_late": lambda k, i: 2 if (k > STEPS - 100 and random.random() < 0.1) else 1,
}

if __name__ == "__main__":
    random.seed(0)
    mode = sys.argv[1] if len(sys.argv) > 1 else "same1"
    print(mode, run(AGES[mode]))
