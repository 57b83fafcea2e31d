import pytest

import drivers
from drivers import DRIVERS, UnknownDriverError, driver_class


def test_every_registered_driver_imports_and_has_settings():
    for name in DRIVERS:
        cls = driver_class(name)
        assert hasattr(cls, "Settings"), name
        for method in ("open", "read", "write", "arm", "disarm", "health", "close", "__enter__", "__exit__"):
            assert callable(getattr(cls, method)), (name, method)


def test_unknown_driver_names_the_choices():
    with pytest.raises(UnknownDriverError, match=r"unknown driver 'serial'.*mavlink, sim, socketcan"):
        driver_class("serial")


def test_missing_dependency_is_a_clear_error(monkeypatch):
    monkeypatch.setitem(drivers.DRIVERS, "ghost", "drivers.no_such_backend_module:Ghost")
    with pytest.raises(UnknownDriverError, match=r"driver 'ghost' cannot be loaded: module 'drivers.no_such_backend_module'"):
        driver_class("ghost")
