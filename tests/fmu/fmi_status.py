"""fmi2 status codes and a call that returns its status instead of raising (fmpy raises
FMICallException on anything but fmi2OK)."""

from fmpy.fmi1 import FMICallException

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4


def status_of(fn, *args):
    try:
        fn(*args)
        return OK
    except FMICallException as e:
        return e.status
