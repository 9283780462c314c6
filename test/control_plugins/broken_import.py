"""A plugin module whose import fails (the tests of controller loading)."""
raise ImportError("this module needs a driver that is not installed")
