"""PersistentService: one persistent proxy for many calls; a failed call drops it, the next one connects afresh;
a transport error on a kept connection is retried once on a fresh one."""
import pytest
import rospy

from eyeinhand.ros import services


class FakeProxy:
    made: list = []

    fail_next: str = ""   # the error the next proxy made raises on its calls ("" = none)

    def __init__(self, name, service_class, persistent=False):
        self.name, self.persistent, self.closed = name, persistent, False
        self.fail, FakeProxy.fail_next = FakeProxy.fail_next, ""
        FakeProxy.made.append(self)

    def __call__(self, **kwargs):
        if self.fail:
            raise rospy.ServiceException(self.fail)
        return kwargs

    def close(self):
        self.closed = True


TRANSPORT = "transport error completing service call: connection reset"
HANDLER = "service [/ik] responded with an error: no solution"


@pytest.fixture
def proxy(monkeypatch):
    FakeProxy.made, FakeProxy.fail_next = [], ""
    monkeypatch.setattr(services.rospy, "ServiceProxy", FakeProxy)
    return services.PersistentService("ik", object)


def test_calls_share_one_persistent_connection(proxy):
    assert [proxy(x=k) for k in range(3)] == [{"x": 0}, {"x": 1}, {"x": 2}]
    assert len(FakeProxy.made) == 1 and FakeProxy.made[0].persistent and FakeProxy.made[0].name == "ik"


def test_a_handler_error_raises_and_the_next_call_reconnects(proxy):
    proxy(x=1)
    FakeProxy.made[0].fail = HANDLER
    with pytest.raises(rospy.ServiceException, match="responded with an error"):
        proxy(x=2)
    assert FakeProxy.made[0].closed and len(FakeProxy.made) == 1
    assert proxy(x=3) == {"x": 3} and len(FakeProxy.made) == 2
    proxy.close()
    assert FakeProxy.made[1].closed


def test_a_kept_connection_that_broke_is_retried_once_on_a_fresh_one(proxy):
    """A server respawned since the last call: its old socket fails, the new server answers the retry."""
    proxy(x=1)
    FakeProxy.made[0].fail = TRANSPORT
    assert proxy(x=2) == {"x": 2}
    assert FakeProxy.made[0].closed and len(FakeProxy.made) == 2


def test_a_transport_error_on_a_fresh_connection_is_not_retried(proxy):
    FakeProxy.fail_next = TRANSPORT
    with pytest.raises(rospy.ServiceException, match="transport error"):
        proxy(x=1)
    assert len(FakeProxy.made) == 1


def test_the_retry_raises_when_the_fresh_connection_fails_too(proxy):
    proxy(x=1)
    FakeProxy.made[0].fail, FakeProxy.fail_next = TRANSPORT, TRANSPORT
    with pytest.raises(rospy.ServiceException, match="transport error"):
        proxy(x=2)
    assert len(FakeProxy.made) == 2 and all(p.closed for p in FakeProxy.made)
