"""Import hook for the interop test only: stands in for the heavy modules that
unifr-api-epuck 1.3.11 imports at module level without declaring them (torch,
torchvision, cv2 for its camera object detection, socketio for its GUI link).

None of them is used by what the test drives (TCP link, speeds, proximity, motor
steps, clean-up). A `sys.meta_path` finder answers exactly these top-level names
(and their submodules) with empty modules whose every attribute is a class, so
`class Conv(nn.Module)` and `torch.device(...)` at import time work; any other
import, numpy included, is the real one. Importing this module installs it.
"""

import importlib.abc
import importlib.machinery
import sys
import types

STUBBED = frozenset({"torch", "torchvision", "cv2", "socketio"})


class _StubMeta(type):
    def __getattr__(cls, name):
        if name.startswith("__"):
            raise AttributeError(name)
        return _StubMeta(name, (_Stub,), {})


class _Stub(metaclass=_StubMeta):
    """Any attribute of a stubbed module: a class, callable, subclassable."""

    def __init__(self, *args, **kwargs):
        pass

    def __getattr__(self, name):
        if name.startswith("__"):
            raise AttributeError(name)
        return _StubMeta(name, (_Stub,), {})

    def __call__(self, *args, **kwargs):
        return _Stub()


class _StubModule(types.ModuleType):
    def __getattr__(self, name):
        if name.startswith("__"):
            raise AttributeError(name)
        return _StubMeta(name, (_Stub,), {})


class _Finder(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    def find_spec(self, fullname, path, target=None):
        if fullname.split(".")[0] in STUBBED:
            return importlib.machinery.ModuleSpec(fullname, self, is_package=True)
        return None

    def create_module(self, spec):
        return _StubModule(spec.name)

    def exec_module(self, module):
        module.__path__ = []


def stubbed_loaded():
    """Names of the stub modules imported so far."""
    return sorted(n for n, m in sys.modules.items() if isinstance(m, _StubModule))


if not any(isinstance(f, _Finder) for f in sys.meta_path):
    sys.meta_path.insert(0, _Finder())
