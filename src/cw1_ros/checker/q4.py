"""Q4: find the submission's rotation services and ask them the cases of :mod:`cw1.checking.q4`.

A service is found at the name the options give (default the template's ``/quat2zyx``,
``/quat2rodrigues``, ``/rotmat2quat``) or, when nothing is there, at any other name whose srv
type's request and response map onto a Q4 layout (:func:`cw1.checking.classify_service`: the
older ``/quatozyx``, ``/quattorodrigues``, ``/rotmattoquat``; a name other than the template's is
advice).  The srv classes are loaded by type name from the caller's workspaces
(``roslib.message.get_service_class``).  Each case is one call with a timeout; after
:data:`MAX_TIMEOUTS` unanswered calls in a row the rest of *that category* is not asked, and a
service that answered nothing in two categories gets one call in each category after them (a
hanging service costs 11 timeouts, not 25).
"""
import re
import threading
from dataclasses import dataclass
from typing import Dict, List, Optional

from cw1 import checking as ck

from .common import ignored_node, service_type

__all__ = ["SERVICES", "TEMPLATE_SERVICES", "MAX_TIMEOUTS", "FoundService", "ServiceFinder", "grade_service"]

#: (part key, the library's service kind, the option attribute holding its name, request role,
#: response role).
SERVICES = (
    ("q4_zyx", "quat2zyx", "zyx_service", "quaternion", "zyx"),
    ("q4_rodrigues", "quat2rodrigues", "rodrigues_service", "quaternion", "vector"),
    ("q4_rotmat", "rotmat2quat", "rotmat_service", "matrix", "quaternion"),
)
TEMPLATE_SERVICES = {"q4_zyx": "/quat2zyx", "q4_rodrigues": "/quat2rodrigues", "q4_rotmat": "/rotmat2quat"}
#: Unanswered calls in a row after which the rest of a category is not asked.
MAX_TIMEOUTS = 3
_ROLE_WORDS = {("quaternion", "zyx"): "quaternion and three angles",
               ("quaternion", "vector"): "quaternion and rotation vector",
               ("matrix", "quaternion"): "rotation matrix and quaternion"}
# Services every node has (rospy and roscpp logger services), never a Q4 service.
_INFRASTRUCTURE = re.compile(r"/(get_loggers|set_logger_level|tf2_frames)$")


@dataclass
class FoundService:
    """A service that answers part ``key``: its name, srv type, class, layouts and node; or, in
    ``problem``, the check that says why it cannot be asked (a layout that maps onto nothing, a
    srv class that cannot be loaded)."""

    key: str
    name: str
    srv_type: str
    node: str
    cls: object = None
    request: Optional[ck.Layout] = None
    response: Optional[ck.Layout] = None
    problem: Optional[ck.Check] = None
    how: str = ""

    @property
    def kind(self):
        return dict((k, kind) for k, kind, _, _, _ in SERVICES)[self.key]


def _load_class(srv_type):
    """(class, "") or (None, why)."""
    import roslib.message
    try:
        cls = roslib.message.get_service_class(srv_type)
    except Exception as exc:        # genpy/roslib raise several kinds for a missing package
        return None, str(exc)
    if cls is None:
        return None, "not found"
    return cls, ""


def _fields(msg_cls):
    return list(zip(msg_cls.__slots__, msg_cls._slot_types))


class ServiceFinder:
    """Classifies the services the master lists, once each, and tells which answers which part."""

    def __init__(self, names: Dict[str, str]):
        """names: {part key: the name to look at first (the option's)}."""
        self.names = dict(names)
        self._known = {}            # service name -> FoundService or None (not a Q4 service)
        self.unloadable = {}        # service name -> srv type whose class could not be loaded

    def _at_given_name(self, key, name, srv_type, node):
        _, kind, _, req_role, res_role = [s for s in SERVICES if s[0] == key][0]
        label = ck.PART_LABELS[key]
        found = FoundService(key, name, srv_type, node, how="at the name asked for")
        cls, why = _load_class(srv_type)
        if cls is None:
            found.problem = ck.Check(label, "field layout", ck.ERROR,
                                     "cannot load the srv type %s (%s): build the submission's workspace and "
                                     "source its devel/setup.bash before running the checker" % (srv_type, why),
                                     diagnosis="the srv class %s is not built, or its workspace not sourced" % srv_type)
            return found
        found.cls = cls
        try:
            found.request = ck.map_layout(_fields(cls._request_class), req_role, "request of %s" % srv_type)
            found.response = ck.map_layout(_fields(cls._response_class), res_role, "response of %s" % srv_type)
        except ck.LayoutError as exc:
            found.problem = ck.Check(label, "field layout", ck.FAIL, str(exc),
                                     diagnosis="the fields of %s are not the %s this service takes and gives"
                                     % (srv_type, _ROLE_WORDS[req_role, res_role]))
        return found

    def _classify(self, name, srv_type, node):
        cls, why = _load_class(srv_type)
        if cls is None:
            self.unloadable[name] = srv_type
            return None
        kinds = {kind: key for key, kind, _, _, _ in SERVICES}
        got = ck.classify_service(name, srv_type, _fields(cls._request_class), _fields(cls._response_class))
        if not got:
            return None
        kind, lin, lout = got
        return FoundService(kinds[kind], name, srv_type, node, cls, lin, lout, how="by its srv type")

    def scan(self, services: Dict[str, List[str]]) -> Dict[str, FoundService]:
        """{part key: FoundService} among ``services`` ({name: [nodes]}, the master's list)."""
        for name, nodes in sorted(services.items()):
            if name in self._known or _INFRASTRUCTURE.search(name) or all(ignored_node(n) for n in nodes):
                continue
            srv_type = service_type(name)
            if not srv_type:
                continue            # its node went away between the list and the probe: next scan
            node = nodes[0] if nodes else ""
            given = [k for k, n in self.names.items() if n == name]
            self._known[name] = (self._at_given_name(given[0], name, srv_type, node) if given
                                 else self._classify(name, srv_type, node))
        found = {}
        for key, name in self.names.items():
            if self._known.get(name) is not None and name in services:
                found[key] = self._known[name]
        for name in sorted(self._known):
            f = self._known[name]
            if f is not None and f.key not in found and name in services and name not in self.names.values():
                found[f.key] = f
        return found


def _call(proxy, request, timeout):
    """(response, None) or (None, why) for one service call with a timeout."""
    import rospy
    box = {}

    def run():
        try:
            box["response"] = proxy.call(request)
        except rospy.ServiceException as exc:
            # rospy quotes the node's message as bytes: b'error processing request: ...'
            box["error"] = "service error: %s" % re.sub(r"""\bb(['"])(.*)\1""", r"\2", str(exc))
        except Exception as exc:          # serialisation errors, vanished connections
            box["error"] = "call failed: %s: %s" % (type(exc).__name__, exc)

    t = threading.Thread(target=run, daemon=True)
    t.start()
    t.join(timeout)
    if t.is_alive():
        return None, "no answer within %g s" % timeout
    if "error" in box:
        return None, box["error"]
    return box["response"], None


def ask(found: FoundService, cases, timeout, make_proxy=None):
    """The answers of the service to ``cases``: numbers, or a str saying why there is none.

    One persistent connection, made again after a call that failed or timed out (a call left
    hanging keeps its own, so the next one never waits behind it).  make_proxy() makes the
    connection (default: a persistent rospy.ServiceProxy of the service)."""
    if make_proxy is None:
        import rospy

        def make_proxy():
            return rospy.ServiceProxy(found.name, found.cls, persistent=True)
    proxy = None
    answers, timeouts, asked, category, silent = [], 0, 0, None, 0
    for case in cases:
        if case.category != category:
            silent += asked > 0 and timeouts == asked       # every call of the category unanswered
            category, timeouts, asked = case.category, 0, 0
        # a service silent in two categories gets one call per category from then on
        budget = MAX_TIMEOUTS if silent < 2 else 1
        if timeouts >= budget:
            answers.append("not asked: %d %s in a row got no answer" % (timeouts, "call" if timeouts == 1 else "calls"))
            continue
        request = found.cls._request_class()
        found.request.fill(request, case.value)
        if proxy is None:
            proxy = make_proxy()
        asked += 1
        response, why = _call(proxy, request, timeout)
        if why is not None and not why.startswith("service error"):
            proxy = None            # a broken or hanging connection: the next call makes a new one
        timeouts = timeouts + 1 if why is not None and why.startswith("no answer") else 0
        if why is None:
            try:
                answers.append(found.response.read(response))
            except ValueError as exc:
                answers.append("unusable response: %s" % exc)
        else:
            answers.append(why)
    return answers


def grade_service(found: FoundService, seed: int, timeout: float, handler_errors=None) -> List[ck.Check]:
    """The checks of one found service: ``service`` (advice when not at the template's name),
    ``field layout`` and one check per category.  handler_errors: a callable giving the
    service node's handler tracebacks (:func:`cw1.checking.logs.callback_errors`), used as the
    cause of failures that carry a service error and no other named cause (in place of the
    error's text, :data:`cw1.checking.SERVICE_ERROR_WORDS`)."""
    label = "%s %s" % (ck.PART_LABELS[found.key], found.name)
    template = TEMPLATE_SERVICES[found.key]
    where = "%s (%s), served by %s" % (found.name, found.srv_type, found.node or "?")
    if found.name == template or found.how == "at the name asked for":
        checks = [ck.Check(label, "service", ck.PASS, where)]
    else:
        checks = [ck.Check(label, "service", ck.ADVICE, "%s, found %s: the template names it %s"
                           % (where, found.how, template))]
    if found.problem is not None:
        found.problem.part = label
        return checks + [found.problem]
    checks.append(ck.Check(label, "field layout", ck.PASS, "%s: request %s; response %s"
                           % (found.srv_type, found.request.text, found.response.text)))
    cases = ck.quaternion_cases(seed) if found.key != "q4_rotmat" else ck.matrix_cases(seed)
    answers = ask(found, cases, timeout)
    graded = ck.grade_rotation_service(found.kind, label, cases, answers,
                                       request_layout=found.request, response_layout=found.response)
    errors = None
    for c in graded:
        generic = not c.diagnosis or c.diagnosis.startswith(ck.SERVICE_ERROR_WORDS)
        if c.status == ck.FAIL and generic and any("service error" in f.answer for f in c.failures):
            if errors is None:
                errors = handler_errors() if handler_errors else None
            if errors is not None:
                c.diagnosis = errors.summary()
    return checks + graded
