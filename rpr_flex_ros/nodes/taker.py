"""Inputs a node takes itself, outside every executor: a subscription's messages, service
requests and the answers to its own service calls, each taken by the thread that acts on
them.

The rcl subscription or service is made on the node's handle (so the graph, `ros2 topic
info` and `ros2 service list` show it under the node) but not registered with the node, so
no executor ever sees it, whatever its kind; the taker waits for it in a wait set of its
own, as rclpy's wait_for_message does. The simulator's loop so takes each effort command
itself (no hand-over between threads, no executor work per command: rclpy 7.1's
MultiThreadedExecutor busy loop, ros2/rclpy#1452, took a whole core per command stream),
and its control services are answered when the loop has done what they ask, with no
executor thread held meanwhile (issue 17: eight blocking reset calls held the eight threads
the pipeline needed).
"""
from __future__ import annotations

import contextlib
import time
from typing import Callable

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.qos import qos_profile_services_default
from rclpy.serialization import deserialize_message
from rclpy.type_support import check_is_valid_msg_type, check_is_valid_srv_type


class Taker:
    """Messages of one topic, taken by the caller: take(timeout) -> [(message, arrival)],
    arrival the time.monotonic() at which it was taken. A message of more than max_bytes
    (serialised) is never decoded: it is dropped, and oversized(its size) told."""

    def __init__(self, node, msg_type, topic: str, qos, max_bytes: int,
                 oversized: Callable[[int], None]) -> None:
        self.msg_type, self.max_bytes, self._oversized = msg_type, max_bytes, oversized
        self.most = qos.depth  # one take drains at most a full queue: a flood cannot hold it
        check_is_valid_msg_type(msg_type)  # loads its type support, as create_subscription
        with node.handle:
            self._sub = _rclpy.Subscription(node.handle, msg_type, topic,
                                            qos.get_c_qos_profile())
        self._wait_set = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, node.context.handle)

    @property
    def topic_name(self) -> str:
        """The subscribed topic's resolved name."""
        with self._sub:
            return self._sub.get_topic_name()

    def get_publisher_count(self) -> int:
        """Publishers matched with the subscription."""
        with self._sub:
            return self._sub.get_publisher_count()

    def take(self, timeout: float) -> list:
        """The messages waiting (at most a queue's depth), after waiting up to timeout s
        (0: not at all) for one."""
        sub = self._sub
        if timeout > 0:
            with sub:
                self._wait_set.clear_entities()
                self._wait_set.add_subscription(sub)
                self._wait_set.wait(round(timeout * 1e9))
        raws = []
        with sub:
            while len(raws) < self.most and (taken := sub.take_message(self.msg_type, True)):
                raws.append((taken[0], time.monotonic()))
        out = []
        for raw, arrival in raws:
            if len(raw) > self.max_bytes:
                self._oversized(len(raw))
            else:
                out.append((deserialize_message(raw, self.msg_type), arrival))
        return out

    def destroy(self) -> None:
        """The subscription goes (once no take uses it)."""
        self._sub.destroy_when_not_in_use()


class Requests:
    """Service servers whose requests the caller takes: serve(timeout) waits up to timeout
    s for requests and hands each to its handler as handler(request, reply); reply(response)
    sends the answer, at once or later, from any thread."""

    def __init__(self, node) -> None:
        self._node = node
        self._services: list[tuple] = []  # (rcl service, srv type, handler)
        self._wait_set = None

    def add(self, srv_type, name: str, handler: Callable) -> None:
        """A service srv_type at name (resolved as the node's), its requests to handler."""
        node = self._node
        check_is_valid_srv_type(srv_type)  # loads its type support, as create_service
        with node.handle:
            srv = _rclpy.Service(node.handle, srv_type, name,
                                 qos_profile_services_default.get_c_qos_profile())
        self._services.append((srv, srv_type, handler))
        self._wait_set = _rclpy.WaitSet(0, 0, 0, 0, len(self._services), 0,
                                        node.context.handle)

    def serve(self, timeout: float) -> None:
        """Wait up to timeout s for requests; hand each one waiting to its handler."""
        if not self._services:
            time.sleep(timeout)
            return
        ws = self._wait_set
        with contextlib.ExitStack() as held:
            ws.clear_entities()
            for srv, _, _ in self._services:
                held.enter_context(srv)
                ws.add_service(srv)
            ws.wait(round(timeout * 1e9))
        for srv, srv_type, handler in self._services:
            while True:
                with srv:
                    request, header = srv.service_take_request(srv_type.Request)
                if header is None:
                    break
                handler(request, self._replier(srv, header))

    def _replier(self, srv, header) -> Callable:
        def reply(response) -> None:
            """Send the answer; a client gone, or the node closing, is no error of the
            caller's (the loop's): logged."""
            try:
                with srv:
                    srv.service_send_response(response, header.request_id)
            except (_rclpy.RCLError, _rclpy.InvalidHandle) as exc:
                self._node.get_logger().warning(f"a service answer was not sent: {exc}")
        return reply

    def destroy(self) -> None:
        """The services go (once no take uses them)."""
        for srv, _, _ in self._services:
            srv.destroy_when_not_in_use()


class Calls:
    """A service client whose answers the caller waits for itself: call(request, timeout)
    -> the response, or None when no server is there or none answered within timeout s
    (from any thread, an executor's callback among them: nothing is spun)."""

    def __init__(self, node, srv_type, name: str) -> None:
        self.srv_type = srv_type
        check_is_valid_srv_type(srv_type)
        with node.handle:
            self._client = _rclpy.Client(node.handle, srv_type, name,
                                         qos_profile_services_default.get_c_qos_profile())
        self._wait_set = _rclpy.WaitSet(0, 0, 0, 1, 0, 0, node.context.handle)

    def available(self) -> bool:
        """Whether a server of the service is on the graph."""
        with self._client:
            return self._client.service_server_is_available()

    def call(self, request, timeout: float, poll: float):
        """Send request and wait up to timeout s (looking every poll s) for its answer."""
        with self._client:
            sequence = self._client.send_request(request)
        deadline = time.monotonic() + timeout
        while (left := deadline - time.monotonic()) > 0:
            with self._client:
                self._wait_set.clear_entities()
                self._wait_set.add_client(self._client)
                self._wait_set.wait(round(min(left, poll) * 1e9))
                header, response = self._client.take_response(self.srv_type.Response)
            if header is not None and header.request_id.sequence_number == sequence:
                return response
        return None

    def destroy(self) -> None:
        """The client goes (once no call uses it)."""
        self._client.destroy_when_not_in_use()
