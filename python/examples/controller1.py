"""Controller 1 of Aranda et al. (2019), eq. 17 with s = s_o and alpha = alpha_o."""

import math
import sys

from enclose_kit import Agent, main


class Controller1(Agent):
    """Controller 1: the pattern at its optimal scale and angle, the target at its centroid."""

    def command(self, obs):
        alpha, s = self.fit(obs)  # eq. 9 and 11, from this agent's own measurements
        (cx, cy), (tx, ty) = self.offset, obs.target  # c_k; q_target - q_k
        ca, sa = math.cos(alpha), math.sin(alpha)
        return (self.gain * (tx + s * (ca * cx - sa * cy)),
                self.gain * (ty + s * (sa * cx + ca * cy)))


if __name__ == "__main__":
    sys.exit(main(Controller1))
