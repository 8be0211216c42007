"""A service client that keeps its connection: for the calls made at the camera's rate (servo, IK).

A plain ``rospy.ServiceProxy`` asks the master where the service is and opens a new TCP connection on
every call; :class:`PersistentService` does that once and keeps the connection open. A call that fails
(the server died, the connection broke, the handler raised) drops the connection and raises as a
plain proxy would, so the next call looks the service up and connects afresh.
"""
from __future__ import annotations

import threading

import rospy


class PersistentService:
    """Callable like ``rospy.ServiceProxy(name, service_class)``; one call at a time."""

    def __init__(self, name: str, service_class):
        self.name = name
        self._service_class = service_class
        self._proxy: rospy.ServiceProxy | None = None
        self._lock = threading.Lock()

    def __call__(self, *args, **kwargs):
        with self._lock:
            reused = self._proxy is not None
            try:
                return self._call(*args, **kwargs)
            except (rospy.ServiceException, rospy.exceptions.TransportException) as err:
                if not (reused and _is_transport_error(err)):
                    raise
            return self._call(*args, **kwargs)

    def _call(self, *args, **kwargs):
        if self._proxy is None:
            self._proxy = rospy.ServiceProxy(self.name, self._service_class, persistent=True)
        try:
            return self._proxy(*args, **kwargs)
        except Exception:
            self._drop()
            raise

    def _drop(self) -> None:
        proxy, self._proxy = self._proxy, None
        if proxy is not None:
            proxy.close()

    def close(self) -> None:
        with self._lock:
            self._drop()


def _is_transport_error(err: Exception) -> bool:
    """A broken connection (rospy raises it as a TransportException, or as a ServiceException that says so),
    not an error the server's handler answered with."""
    return isinstance(err, rospy.exceptions.TransportException) or str(err).startswith("transport error")
