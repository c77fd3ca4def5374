# Copyright 2026 The bspline_pnp Authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""Benchmark: simulated seconds per wall second on the default Delta.

Runs the EAC move plus its residual window (2.2 s simulated) in batch mode, in the node's
chunks of 10 steps (100 Hz joint_states), with the drive's loop at the control rate
(servo_period = dt) and with the Pinocchio backend for comparison. Target: at least 20x
real time. Prints; asserts nothing.
"""

from benchtools import timed
from bspline_pnp.motion.timing import PAPER_LIMITS
from bspline_pnp.robots.plan import plan_for_robot
from bspline_pnp.simulation.closed_loop import Reference, Session, SimulationSettings, Simulator
from bspline_pnp.simulation.settings import build_config, load_values


def _rate(function, simulated, repeats):
    return simulated / timed(function, repeats)[0]


def main():
    """Run the benchmark and print the table."""
    config = build_config(load_values(), 'bench')
    robot = config.robot
    move = robot.reference_move
    result = plan_for_robot(robot, move['start'], move['goal'], move['height'], PAPER_LIMITS)
    reference = Reference.from_samples(result.joints)
    simulated = reference.duration + config.simulation.residual_window

    def batch(settings=config.simulation):
        Simulator(robot, settings, reference.position[0]).execute(reference)

    def chunks():
        session = Session(robot, config.simulation, reference.position[0])
        session.submit(reference)
        while session.executing:
            session.advance(10)

    pinocchio = SimulationSettings(**{**vars(config.simulation), 'backend': 'pinocchio'})
    slow_loop = SimulationSettings(**{**vars(config.simulation),
                                      'servo_period': config.simulation.dt})
    short = 0.05
    rows = [('batch, compiled Delta dynamics', _rate(batch, simulated, 10)),
            ('node chunks of 10 steps, compiled', _rate(chunks, simulated, 10)),
            ('batch, drive loop at the control rate', _rate(lambda: batch(slow_loop),
                                                            simulated, 10)),
            ('batch, Pinocchio backend (first 0.05 s)', _rate(
                lambda: Simulator(robot, pinocchio, reference.position[0]).execute(
                    Reference(reference.names, reference.t[:51], reference.position[:51],
                              reference.velocity[:51], reference.acceleration[:51],
                              reference.effort[:51]), window=0.0), short, 3))]
    print(f'{robot.name}: EAC move + {config.simulation.residual_window:g} s window, dt = '
          f'{config.simulation.dt * 1e3:g} ms, drive loop and RK4 at '
          f'{config.simulation.servo_period * 1e3:g} ms')
    print(f'{"":>44} {"simulated s per wall s":>24}')
    for name, rate in rows:
        print(f'{name:>44} {rate:24.1f}')
    print(f'target: at least 20x real time; node chunks reach {rows[1][1]:.0f}x')


if __name__ == '__main__':
    main()
