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

"""The planner node: serves /plan_pick_place and streams the JointTrajectory to drive bridges.

Service ``plan_pick_place`` (``nav_msgs/srv/GetPlan``): ``start`` and ``goal`` are the
pick and place poses in the base frame; ``tolerance`` is ignored. A start left out (its
quaternion all zeros) plans from the robot's state, read from ``joint_states``; a given
start farther than ``state_tolerance`` from that state is refused. The response holds the
via points P1..P5, stamped with the planned start plus their times; it is empty on
failure. On success the node publishes the JointTrajectory on ``joint_trajectory``, the
dense path on ``planned_path`` and a report on ``/diagnostics``, right after the response
has gone out (the points are made before the response, so a success always has its
trajectory); on failure only an ERROR report and a log line. A request that arrives
while a move of ours executes is planned from that move's goal, ``dwell`` after it, and
published as one trajectory holding the rest of what executes and the new move, stamped
with the instant it continues from (``ros.schedule``): moves back to back. Every
``status_period`` a status report (plans, failures, whether a joint state arrives) goes to
``/diagnostics`` as well. Requests are served one at a time (one mutually exclusive
callback group on a single-threaded executor); up to ``service_queue_depth`` pipelined
requests wait their turn; the callback never raises. With ``wait_for_subscribers`` the
service is offered only once that many subscriptions (the simulator, a drive bridge, a
recorder) are matched on ``joint_trajectory``, and the ``planned_path`` reader of each node
among them that reads it too (a recorder) is matched as well. A request answered before a
stop signal has its trajectory published before the node goes. Another server of the same service
name stops the planner at start-up (or, if it appears later, is reported as an ERROR every
``status_period``). An override (``-p``) of a parameter the node does not have is refused
at start-up.

Configuration: the parameter ``config_file`` names a planner file (default
``share/bspline_pnp/config/planner.yaml``), read and checked before anything starts; the
other parameters take their values from it, and ``--ros-args -p`` or ``--params-file``
override them (checked the same way). A bad file or value stops the node with exit
status 1 and a message naming the file, key, value and allowed range. Runtime
``set_parameters`` is checked as a whole and applies from the next plan.
"""

from __future__ import annotations

import collections
import gc
import sys
import time
import traceback

from bspline_pnp.common.errors import BsplinePnpError, ConfigurationError, InvalidRequestError
from bspline_pnp.robots import kernels
from bspline_pnp.ros import conversions
from bspline_pnp.ros.answers import resend_dropped_answers
from bspline_pnp.ros.execution import EXECUTED, Follower, Move
from bspline_pnp.ros.node_parameters import apply_or_refuse, configure, OVERRIDES, run_node, \
    updated_values
from bspline_pnp.ros.pick_place import NO_STATE, plan_request
from bspline_pnp.ros.planner_settings import build_settings, load_values, NODE_NAME, PARAMETERS, \
    PlannerSettings, SPECS
from bspline_pnp.ros.robot_state import StateWatch
from bspline_pnp.ros.schedule import Schedule, Segment
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Path
from nav_msgs.srv import GetPlan
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

#: How often the planner looks whether its trajectory has its subscribers [s].
MATCH_CHECK = 0.05
#: How often the planner looks whether a move it follows got no joint state at all [s].
FOLLOW_CHECK = 0.1
#: After its T, a move of ours still explains the robot's motion this long (it settles) [s].
SETTLING = 0.5
#: A joint state stamped within this long before its receipt (or STAMP_AHEAD after it)
#: was stamped on our clock: its moves are followed at its stamp [s].
STAMP_AGE = 1.0
STAMP_AHEAD = 0.005
#: Longest a stopping planner waits for the subscribers of a trajectory it published in
#: its stop (answered just before the signal) to acknowledge it [s].
LAST_PLAN_ACK = 1.0
#: Least time [s] between the publication of a queued move and its start: one that went
#: out later (a busy machine) starts later, so that its delivery and the consumer's take-in
#: do not begin it part way (a fresh-clone CI run: a queued move that went out after its
#: start, at rest, was begun that far in and left the path tolerance).
DELIVERY_LEAD = 0.03


class PlannerNode(Node):
    """Thin ROS wrapper around ``pick_place.plan_request``."""

    def __init__(self):
        """Read and check the configuration, declare the parameters, wire up the interfaces.

        Raises:
            ConfigurationError: A bad planner file, robot file or parameter value.
        """
        super().__init__(NODE_NAME)
        self._settings, source = configure(self, PARAMETERS, load_values, build_settings,
                                           'planner.yaml')
        self.add_on_set_parameters_callback(self._on_set_parameters)
        settings = self._settings
        durability = (DurabilityPolicy.TRANSIENT_LOCAL
                      if settings.durability == 'transient_local' else DurabilityPolicy.VOLATILE)
        # A late subscriber of transient_local gets the last plan only, never a backlog.
        depth = 1 if durability == DurabilityPolicy.TRANSIENT_LOCAL else settings.queue_depth
        qos = QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE, durability=durability)
        self._trajectory = self.create_publisher(JointTrajectory, 'joint_trajectory', qos)
        self._path = self.create_publisher(Path, 'planned_path', qos)
        self._diagnostics = self.create_publisher(DiagnosticArray, '/diagnostics', QoSProfile(
            depth=settings.queue_depth, reliability=ReliabilityPolicy.RELIABLE))
        self._outbox = collections.deque()
        self._flush = self.create_guard_condition(self._publish_pending)
        self._watch = StateWatch(settings.robot.limits)  # the robot's latest joint state
        self._schedule = Schedule()  # the moves published that have not ended
        self._follower = self._make_follower(settings)
        self._plan_id = 0  # of the last plan
        self._via = None  # the response's Path, filled again for each plan
        # Whether the standing "no joint state" warning was logged: rclpy's logger costs
        # about 0.4 ms a call (it reads the caller's source line) even when its ``once``
        # filter drops the message, so a plan does not call it again.
        self._told_no_state = False
        self._counts = {'planned': 0, 'failed': 0, 'answers_lost': 0}
        self._service = None
        self._missing = []
        # Best effort takes a reliable publisher too (joint_state_broadcaster, the simulator).
        self._state_reader = self.create_subscription(
            JointState, 'joint_states', self._on_state, QoSProfile(
                depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
        self._state_topic = self.resolve_topic_name('joint_states')
        self.create_timer(settings.status_period, self._report_status)
        self.create_timer(FOLLOW_CHECK, self._expire_move)
        # Compiled kernels loaded (or, in a fresh install, compiled) before the first request.
        self.get_logger().info(kernels.loading(settings.robot))
        began = time.perf_counter()
        kernels.warm_up(settings.robot)
        conversions.warm_up()  # the trajectory's and the path's writers
        self.get_logger().info(f'planning kernels ready in {time.perf_counter() - began:.1f} s')
        self._service_name = self.resolve_service_name('plan_pick_place')
        if self.count_services(self._service_name):
            raise ConfigurationError(OVERRIDES, 'plan_pick_place', self._service_name,
                                     'a service name no other node serves; served by '
                                     f'{self._other_servers()} (two planners would both '
                                     'answer and both publish); use another namespace')
        self._source = source
        self._waiting_since = time.monotonic()
        self._wait_timer = self.create_timer(MATCH_CHECK, self._check_matched)
        self.get_logger().info(f'waiting for {self._awaited()} before serving '
                               'plan_pick_place')

    def _awaited(self) -> str:
        """Say in words what the node waits for before it serves."""
        waits = []
        if (self._watch.position is None
                and time.monotonic() - self._waiting_since < self._settings.state_wait):
            waits.append(f'a joint state of the robot (at most {self._settings.state_wait:g} s)')
        if self._settings.wait_for_subscribers:
            waits.append(f'{self._settings.wait_for_subscribers} subscription(s) on '
                         f'{self._trajectory.topic_name}')
        return ' and '.join(waits) or 'its next check (all it waits for is here)'

    def _offer_service(self) -> None:
        settings = self._settings
        # KEEP_LAST N overwrites the oldest waiting request once N are queued, and neither
        # side hears of it (150 pipelined, 102 answered): KEEP_ALL keeps every one.
        depth = settings.service_queue_depth
        self._service = self.create_service(
            GetPlan, 'plan_pick_place', self._on_request, qos_profile=QoSProfile(
                depth=max(depth, 1), reliability=ReliabilityPolicy.RELIABLE,
                history=HistoryPolicy.KEEP_ALL if depth == 0 else HistoryPolicy.KEEP_LAST))
        resend_dropped_answers(self._service, self.get_logger(), self._count_lost_answer)
        # What exists now lives as long as the node: keep it out of the collector's full
        # passes, which otherwise stall a request for tens of milliseconds now and then.
        gc.freeze()
        self.get_logger().info(
            f'serving plan_pick_place for {settings.robot.name} in {settings.base_frame} '
            f'(policy {settings.policy}, {self._source})')

    def _count_lost_answer(self) -> None:
        self._counts['answers_lost'] += 1

    def _other_servers(self) -> str:
        """Name the other nodes that serve our plan_pick_place, as far as the graph knows."""
        me = self.get_fully_qualified_name()
        out = []
        for name, namespace in self.get_node_names_and_namespaces():
            full = namespace.rstrip('/') + '/' + name
            if full == me:
                continue
            try:
                served = self.get_service_names_and_types_by_node(name, namespace)
            except Exception:  # noqa: B902 - a node that left the graph meanwhile
                continue
            if any(service == self._service_name for service, _ in served):
                out.append(full)
        # The graph counts a server (endpoint discovery) before it names its node.
        return ', '.join(out) or 'a node the graph does not name yet'

    def _not_matched(self) -> list:
        """List what the node still waits for: the trajectory's subscribers, if too few.

        Also the path readers of the nodes that read the trajectory (a recorder): a
        subscription is matched writer by writer, and a plan published before the path's
        reader is matched would be missing from the recording.
        """
        wanted = self._settings.wait_for_subscribers
        count = self._trajectory.get_subscription_count()
        if count < wanted:
            return [f'{self._trajectory.topic_name} subscribers ({count} of {wanted})']
        readers = {(info.node_namespace, info.node_name) for info in
                   self.get_subscriptions_info_by_topic(self._trajectory.topic_name)}
        path = self._path.topic_name
        needed = sum((info.node_namespace, info.node_name) in readers
                     for info in self.get_subscriptions_info_by_topic(path))
        matched = self._path.get_subscription_count()
        return [] if matched >= needed else [f'{path} subscribers ({matched} of {needed})']

    def _check_matched(self) -> None:
        missing = self._not_matched() if self._settings.wait_for_subscribers else []
        waited = time.monotonic() - self._waiting_since
        if missing and waited < self._settings.subscriber_timeout:
            return
        if self._watch.position is None and waited < self._settings.state_wait:
            return
        self.destroy_timer(self._wait_timer)
        if self._watch.position is None:
            self.get_logger().warning(
                f'no joint state of the robot within {self._settings.state_wait:g} s; '
                'serving anyway: plans from a given start are not checked against the robot')
        if missing:
            self.get_logger().error(
                f'still missing after {waited:.3g} s: {missing}; serving anyway (plans sent '
                'to no subscriber are executed by nobody)')
            self._missing = missing
        self._offer_service()

    @property
    def settings(self) -> PlannerSettings:
        """The settings the next plan uses."""
        return self._settings

    def _on_set_parameters(self, parameters) -> SetParametersResult:
        values = updated_values(self._settings.values, parameters, SPECS)

        def apply():  # one reference swap: the next plan sees all or nothing
            settings = build_settings(values, '<set_parameters>')
            if settings.robot.joint_names != self._settings.robot.joint_names:
                # the last state was the old robot's, in its joint order: never the new one's
                self._watch = StateWatch(settings.robot.limits)
            else:
                self._watch.limits = settings.robot.limits
            follower = self._make_follower(settings)
            follower.moves = self._follower.moves  # the moves under way are still followed
            self._follower = follower
            self._settings = settings
        return apply_or_refuse(apply)

    @staticmethod
    def _make_follower(settings: PlannerSettings) -> Follower:
        n = len(settings.robot.joint_names)
        return Follower(settings.robot.joint_names,
                        np.resize(settings.path_tolerance, n),
                        np.resize(settings.goal_tolerance, n), settings.goal_time,
                        settings.still_velocity)

    def _on_state(self, message: JointState) -> None:
        now_ns = self.get_clock().now().nanoseconds
        watch = self._watch
        try:
            ours = watch.update(message.name, message.position, message.velocity, now_ns)
            if ours and watch.problem is None:
                for outcome in self._follower.updates(watch.position, watch.velocity,
                                                      self._measured_at(message, now_ns)):
                    self._report_outcome(outcome)
        except Exception:  # noqa: B902 - a callback must never raise
            self.get_logger().error('internal error on a joint state:\n'
                                    + traceback.format_exc())

    @staticmethod
    def _measured_at(message: JointState, now_ns: int) -> int:
        """When the state was measured: its stamp, if on our clock (else its receipt).

        A state that spent a while on its way (a driver that sends several at once) is
        compared with where the move was when it was measured, not when it arrived.
        """
        stamp = message.header.stamp.sec * 10**9 + message.header.stamp.nanosec
        if -STAMP_AHEAD * 1e9 <= now_ns - stamp <= STAMP_AGE * 1e9:
            return stamp
        return now_ns

    def _expire_move(self) -> None:
        self._report_outcome(self._follower.expire(self.get_clock().now().nanoseconds))

    def _report_outcome(self, outcome) -> None:
        """Publish how a move ended (one report per move, with its plan id)."""
        if outcome is None:
            return
        text = f'plan {outcome.plan_id}: {outcome.outcome}: {outcome.detail}'
        if outcome.outcome == EXECUTED:  # (rclpy fixes a call site's severity: two calls)
            self.get_logger().info(text)
        else:
            self.get_logger().error(text)
        try:
            self._diagnostics.publish(conversions.execution_report(
                outcome, self._settings.robot.name, self.get_clock().now().nanoseconds,
                self.get_fully_qualified_name()))
        except Exception:  # noqa: B902 - reporting must not take the node down
            self.get_logger().error('could not publish an outcome:\n' + traceback.format_exc())

    def _state_publishers(self) -> list:
        """Name the nodes that publish joint_states."""
        return [f'{i.node_namespace.rstrip("/")}/{i.node_name}'
                for i in self.get_publishers_info_by_topic(self._state_topic)]

    def _checked_state(self, now_ns: int, moving: bool = False):
        """Return the robot's positions to plan from, None if none is known (``StateWatch``).

        ``moving``: a move of ours executes, so the robot's motion is not checked.

        Raises:
            InvalidRequestError: More than one node publishes joint_states, or the state is
                stale, invalid, or of a robot in motion.
        """
        # The publishers this reader is matched with: the sources of the state it hears
        # (a local count, where the graph's count_publishers took 0.08 ms of a request).
        if self._state_reader.get_publisher_count() > 1:
            publishers = self._state_publishers()
            if len(publishers) > 1:
                raise InvalidRequestError(
                    'joint_states publishers', publishers, '1 (the robot driver)',
                    'two sources of the robot state: a plan could start from either; stop '
                    'one (the simulator beside a real driver?) or remap it')
        settings = self._settings
        ends = self._schedule.end_ns() + int(SETTLING * 1e9) if self._schedule.segments else 0
        return self._watch.checked(now_ns, settings.state_timeout,
                                   0.0 if moving else settings.still_velocity, ends)

    def _report_status(self) -> None:
        now_ns = self.get_clock().now().nanoseconds
        settings = self._settings
        watch = self._watch
        level = DiagnosticStatus.OK
        publishers = self._state_reader.get_publisher_count()
        if watch.position is None:
            level, state = DiagnosticStatus.WARN, 'no joint state received'
        else:
            age = watch.age(now_ns)
            state = f'joint state {age:.3g} s old'
            if settings.state_timeout > 0.0 and age > settings.state_timeout:
                level = DiagnosticStatus.WARN
                state += f': stale (state_timeout {settings.state_timeout:g} s)'
            if watch.problem is not None:
                level = DiagnosticStatus.WARN
                state += f': {watch.problem}'
        if publishers > 1:
            level = DiagnosticStatus.WARN
            state += f'; {publishers} publishers of joint_states: {self._state_publishers()}'
        serving = 'serving plan_pick_place'
        if self._service is None:
            serving = f'waiting for {self._awaited()}'
        elif self._missing:
            level = DiagnosticStatus.ERROR
            serving += f'; missing {", ".join(self._missing)}'
        if self._service is not None and self.count_services(self._service_name) > 1:
            others = self._other_servers()
            level = DiagnosticStatus.ERROR
            serving += f'; also served by {others}: two planners answer'
            self.get_logger().error(f'{self._service_name} is also served by {others}: '
                                    'every request gets two plans')
        values = [('robot', settings.robot.name), ('plans', str(self._counts['planned'])),
                  ('failures', str(self._counts['failed'])),
                  ('ignored_joint_states', str(watch.ignored)),
                  ('answers_lost', str(self._counts['answers_lost'])),
                  ('joint_state', state), ('effort', settings.effort),
                  ('trajectory_subscribers', str(self._trajectory.get_subscription_count())),
                  ('joint_state_publishers', str(publishers))]
        try:
            self._diagnostics.publish(conversions.status_report(
                self.get_fully_qualified_name(), level,
                f'{serving}; {state}', settings.robot.name, now_ns, values))
        except Exception:  # noqa: B902 - reporting must not take the node down
            self.get_logger().error('could not publish the status:\n' + traceback.format_exc())

    def _on_request(self, request, response):
        settings = self._settings
        now_ns = self.get_clock().now().nanoseconds
        robot = settings.robot.name
        schedule = self._schedule
        # A robot executes our moves (else this is a planning service only), and one of
        # them is under way (not yet decided): queue on them.
        queued = (self._watch.position is not None and schedule.executing(now_ns)
                  and bool(self._outbox or self._follower.moves))
        try:
            state = self._checked_state(now_ns, moving=queued)
            after = ''
            if queued:  # planned from the goal of what executes, to follow it
                state, after = schedule.goal(), str(schedule.last_plan())
            outcome = plan_request(settings, conversions.pose_request(request.start),
                                   conversions.pose_request(request.goal), state, after)
            points = conversions.trajectory_points(outcome, settings.point_tolerance)
            start_ns = now_ns + int(round(settings.start_delay * 1e9))
            # the trajectory's stamp (made after the answer); a queued move's is set then
            stamp_ns = None if queued else start_ns if settings.stamp_policy == 'now' else 0
        except BsplinePnpError as error:
            self._fail(error, robot, now_ns, request)
            return response
        except Exception as error:  # noqa: B902 - a callback must never raise
            self.get_logger().error('internal error while planning:\n' + traceback.format_exc())
            self._fail(error, robot, now_ns, request)
            return response
        for warning in outcome.warnings:
            if warning.startswith(NO_STATE):  # a standing condition: logged once, not per plan
                if not self._told_no_state:
                    self._told_no_state = True
                    self.get_logger().warning(warning)
            else:
                self.get_logger().warning(warning)
        self._plan_id += 1
        segment = Segment(self._plan_id, 0.0, points.t, points.position, points.velocity,
                          points.acceleration, points.effort)
        if queued:
            schedule.append(segment, settings.dwell)
        else:  # anchored where it starts (on receipt: set again when it is published)
            schedule.restart(start_ns if settings.stamp_policy == 'now' else now_ns, segment)
        start_ns = schedule.begin_ns(segment)
        # The response goes out first; the messages (and the poses' texts of the report) are
        # made and published as soon as this callback returns (a queued move's: the rest of
        # what executes, from then on).
        self._outbox.append((outcome, points, stamp_ns, settings.effort == 'feed_forward',
                             segment, settings.base_frame, robot, now_ns, request))
        self._flush.trigger()
        self._counts['planned'] += 1
        # One Path filled per response: sent before the next request's callback runs
        self._via = response.plan = conversions.via_path(outcome, settings.base_frame, start_ns,
                                                         self._via)
        return response

    def _publish_pending(self) -> None:
        schedule = self._schedule
        while self._outbox:
            outcome, points, stamp_ns, feed_forward, segment, frame, robot, now_ns, \
                request = self._outbox.popleft()
            settings = self._settings
            try:
                start, goal = conversions.pose_text(request.start), conversions.pose_text(
                    request.goal)
                queued = stamp_ns is None
                count = len(segment.t)
                if not queued:
                    trajectory = conversions.trajectory_cdr(outcome.result.joints.names, frame,
                                                            stamp_ns, points, feed_forward)
                else:  # the rest of what executes, from this instant, then this move
                    # stamped with that instant, so that its delivery takes nothing off it
                    at_ns = self.get_clock().now().nanoseconds
                    late = schedule.not_before(segment, at_ns, DELIVERY_LEAD)
                    if late > 0.0:
                        self.get_logger().warning(
                            f'plan {segment.plan_id} went out {(DELIVERY_LEAD - late) * 1e3:.1f}'
                            f' ms before its planned start (DELIVERY_LEAD is '
                            f'{DELIVERY_LEAD * 1e3:g} ms): it starts {late * 1e3:.1f} ms later')
                    points = schedule.points_from(at_ns)
                    count = len(points.t)
                    trajectory = conversions.trajectory_cdr(
                        outcome.result.joints.names, frame, at_ns, points, feed_forward)
                self._trajectory.publish(trajectory)
                if (not queued and settings.stamp_policy != 'now'
                        and schedule.segments[0] is segment):
                    schedule.anchor_ns = self.get_clock().now().nanoseconds  # on receipt
                start_ns = schedule.begin_ns(segment)
                if self._watch.position is not None:  # a robot to follow the move on
                    joints = outcome.result.joints
                    for ended in self._follower.begin(Move(
                            segment.plan_id, start_ns, np.asarray(joints.t),
                            np.asarray(joints.position), start, goal), queued):
                        self._report_outcome(ended)
                self._path.publish(conversions.dense_path(outcome, frame, start_ns))
                self._diagnostics.publish(conversions.success_report(
                    outcome, robot, now_ns, start, goal, self.get_fully_qualified_name(),
                    count, segment.plan_id))
            except Exception:  # noqa: B902 - a callback must never raise
                self.get_logger().error('could not publish a plan:\n' + traceback.format_exc())

    def on_stop(self, executor) -> None:
        """Publish what was answered before the stop signal, and see it acknowledged.

        Also a plan published just before the stop: the middleware drops what its writer
        has not delivered when the node is destroyed.
        """
        if self._outbox:
            self._publish_pending()
        if not self._counts['planned']:
            return
        deadline = time.monotonic() + LAST_PLAN_ACK  # for both topics together
        for publisher in (self._trajectory, self._path):
            left = max(0.0, deadline - time.monotonic())
            if not publisher.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                self.get_logger().warning(f'stopped with the last plan on '
                                          f'{publisher.topic_name} not acknowledged by every '
                                          f'subscriber within {LAST_PLAN_ACK:g} s')

    def _fail(self, error, robot, now_ns, request) -> None:
        self._counts['failed'] += 1
        self.get_logger().error(f'plan_pick_place failed: {error}')
        try:
            self._diagnostics.publish(conversions.failure_report(
                error, robot, now_ns, conversions.pose_text(request.start),
                conversions.pose_text(request.goal), self.get_fully_qualified_name()))
        except Exception:  # noqa: B902 - reporting must not take the node down
            self.get_logger().error('could not publish the failure report:\n'
                                    + traceback.format_exc())


def main(args=None) -> int:
    """Run the planner node until shutdown; exit status 1 on a configuration error."""
    return run_node(PlannerNode, NODE_NAME, args)


if __name__ == '__main__':
    sys.exit(main())
