"""A kit agent whose law goes wrong: Controller 1, except that it returns NaN at ticks 50-54
and raises at ticks 100-104. The kit must send nothing for those ticks."""

import math
import sys

from enclose_kit import Agent, main


class BadLaw(Agent):
    """Controller 1 with a NaN and an exception in it."""

    def command(self, obs):
        tick = obs.header.tick
        if 100 <= tick < 105:
            raise RuntimeError(f"the law broke at tick {tick}")
        alpha, s = self.fit(obs)
        (cx, cy), (tx, ty) = self.offset, obs.target
        ca, sa = math.cos(alpha), math.sin(alpha)
        vx = self.gain * (tx + s * (ca * cx - sa * cy))
        vy = self.gain * (ty + s * (sa * cx + ca * cy))
        return (math.nan, vy) if 50 <= tick < 55 else (vx, vy)


if __name__ == "__main__":
    sys.exit(main(BadLaw))
