"""PersistentService: one persistent proxy for many calls; a failed call drops it, the next one connects afresh."""
import pytest
import rospy

from eyeinhand.ros import services


class FakeProxy:
    made: list = []

    def __init__(self, name, service_class, persistent=False):
        self.name, self.persistent, self.closed, self.fail = name, persistent, False, False
        FakeProxy.made.append(self)

    def __call__(self, **kwargs):
        if self.fail:
            raise rospy.ServiceException("transport error completing service call")
        return kwargs

    def close(self):
        self.closed = True


@pytest.fixture
def proxy(monkeypatch):
    FakeProxy.made = []
    monkeypatch.setattr(services.rospy, "ServiceProxy", FakeProxy)
    return services.PersistentService("ik", object)


def test_calls_share_one_persistent_connection(proxy):
    assert [proxy(x=k) for k in range(3)] == [{"x": 0}, {"x": 1}, {"x": 2}]
    assert len(FakeProxy.made) == 1 and FakeProxy.made[0].persistent and FakeProxy.made[0].name == "ik"


def test_a_failed_call_raises_and_the_next_one_reconnects(proxy):
    proxy(x=1)
    FakeProxy.made[0].fail = True
    with pytest.raises(rospy.ServiceException):
        proxy(x=2)
    assert FakeProxy.made[0].closed
    assert proxy(x=3) == {"x": 3} and len(FakeProxy.made) == 2
    proxy.close()
    assert FakeProxy.made[1].closed
