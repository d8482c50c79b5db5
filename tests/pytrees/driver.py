"""Ticks policyc's `--emit py-trees` modules in the real py_trees against a symbolic world.

Run by the tests of `tests/pytrees` (policyc-pytrees) as `python driver.py JOB.json`; prints one
JSON object to stdout. The job is a list of requests:

  {"outline": "/path/module.py"}
      imports the module, builds its tree with stub factories, and answers the tree's outline:
      one node per line in pre-order, four spaces of indentation per depth,
      `Class[ attributes] name`, where Class is the py_trees class the node is (or derives from),
      `/Own` added for the module's own classes (`Behaviour/Condition RobotAt(cube)`).

  {"run": "/path/module.py", "world": {...}, "durations": {"MoveTo": 2}, "default_duration": 3,
   "failures": [["MoveTo", ["cube"], 1]], "max_ticks": 100, "stop": "success"}
      imports the module, builds its tree with factories of a symbolic world, and ticks it with
      `BehaviourTree.tick()` until the root returns SUCCESS ("success"), SUCCESS or FAILURE
      ("completed"), or `max_ticks` ticks have run ("never"); then stops the tree (a running
      skill is cancelled, counted in the last tick). Answers every skill event as
      [tick, "start" | "success" | "failure" | "cancel", "MoveTo(cube)"], the root's status per
      tick, and every start that came while another call was still running.

  {"errors": "/path/module.py"}
      calls create_tree with factories that break its contract (none at all, a factory that
      returns no behaviour, one that is not callable, one behaviour for every node) and answers
      what each raised ("ValueError: ..."), null for none (and for valid factories, "valid").

Every answer has "error": null, or the Python traceback when the request failed.

The world is policyc's symbolic world (runtime/core/src/symbolic/mod.rs), on names:
- the facts are a set of ground atoms; at the start every `always` goal of every task holds
  ("initial"); an exclusive condition drops its other instances when one is set;
- a skill's call starts in `initialise` and is polled by `update` in the same tick: it runs
  for its duration in ticks counting that tick, then applies the skill's declared effects, `del`
  first (None matches any entity) then `post`, and returns SUCCESS; a call whose (ground)
  pre-conditions do not hold fails at its first poll; a scripted failure ("failures": skill,
  arguments or null for any, count) makes the next calls run their duration and fail without
  effects; a cancelled call (`terminate(INVALID)` while RUNNING) has no effect;
- the clock is the world's: `time.monotonic()` returns the tick number, one second per tick,
  as policyc's symbolic world's time does, so py_trees' Timeout and the module's Backoff count
  world time.
"""

import importlib.util
import json
import sys
import time
import traceback

import py_trees
import py_trees.version

Status = py_trees.common.Status


def label(name, args):
    return name + ("(" + ", ".join(args) + ")" if args else "")


def load(path, counter=[0]):
    counter[0] += 1
    spec = importlib.util.spec_from_file_location(f"policyc_generated_{counter[0]}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class Call:
    def __init__(self, skill, args, remaining, fails):
        self.skill = skill
        self.args = args
        self.remaining = remaining
        self.fails = fails
        self.active = True


class World:
    def __init__(self, spec, durations, default_duration, failures):
        self.conditions = spec["conditions"]
        self.skills = spec["skills"]
        self.facts = set()
        for name, args in spec["initial"]:
            self.set_fact(name, tuple(args))
        self.durations = durations
        self.default_duration = default_duration
        # [skill, arguments or None, calls still to fail]
        self.failures = [[skill, None if args is None else tuple(args), count] for skill, args, count in failures]
        self.tick = 0
        self.events = []
        self.active = []
        self.overlaps = []

    def clock(self):
        return float(self.tick)

    def set_fact(self, name, args):
        if self.conditions[name]["exclusive"]:
            self.facts = {fact for fact in self.facts if fact[0] != name}
        self.facts.add((name, args))

    def holds(self, name, args):
        arity = self.conditions[name]["arity"]
        if len(args) != arity:
            raise AssertionError(f"condition {label(name, args)} called with {len(args)} arguments; it takes {arity}")
        return (name, tuple(args)) in self.facts

    def instantiate(self, pattern, args):
        """(condition, arguments) with None for a wildcard."""
        condition, pattern_args = pattern
        out = []
        for arg in pattern_args:
            if arg[0] == "param":
                out.append(args[arg[1]])
            elif arg[0] == "entity":
                out.append(arg[1])
            else:
                out.append(None)
        return condition, tuple(out)

    def unmet_precondition(self, skill, args):
        for pattern in self.skills[skill]["pre"]:
            condition, ground = self.instantiate(pattern, args)
            if None in ground:
                continue
            if (condition, ground) not in self.facts:
                return label(condition, ground)
        return None

    def begin(self, skill, args):
        key = label(skill, args)
        if self.active:
            self.overlaps.append([self.tick, key, [label(c.skill, c.args) for c in self.active]])
        self.events.append([self.tick, "start", key])
        if self.unmet_precondition(skill, args) is not None:
            call = Call(skill, args, 1, True)
        else:
            fails = False
            for budget in self.failures:
                if budget[2] > 0 and budget[0] == skill and (budget[1] is None or budget[1] == args):
                    budget[2] -= 1
                    fails = True
                    break
            duration = max(1, self.durations.get(skill, self.default_duration))
            call = Call(skill, args, duration, fails)
        self.active.append(call)
        return call

    def poll(self, call):
        if not call.active:
            raise AssertionError(f"py_trees ticked {label(call.skill, call.args)}, whose call has ended")
        call.remaining -= 1
        if call.remaining > 0:
            return Status.RUNNING
        call.active = False
        self.active.remove(call)
        key = label(call.skill, call.args)
        if call.fails:
            self.events.append([self.tick, "failure", key])
            return Status.FAILURE
        self.complete(call.skill, call.args)
        self.events.append([self.tick, "success", key])
        return Status.SUCCESS

    def cancel(self, call):
        call.active = False
        self.active.remove(call)
        self.events.append([self.tick, "cancel", label(call.skill, call.args)])

    def complete(self, skill, args):
        definition = self.skills[skill]
        for pattern in definition["del"]:
            condition, wanted = self.instantiate(pattern, args)
            self.facts = {
                fact
                for fact in self.facts
                if not (
                    fact[0] == condition
                    and len(fact[1]) == len(wanted)
                    and all(w is None or w == h for w, h in zip(wanted, fact[1]))
                )
            }
        for pattern in definition["post"]:
            condition, ground = self.instantiate(pattern, args)
            if None not in ground:
                self.set_fact(condition, ground)


class WorldSkill(py_trees.behaviour.Behaviour):
    """One action node's skill in the world: starts a call in `initialise`, polls it in `update`,
    cancels it when stopped while RUNNING."""

    def __init__(self, world, skill, args):
        super().__init__(name=label(skill, args))
        self.world = world
        self.skill = skill
        self.args = tuple(args)
        self.call = None

    def initialise(self):
        self.call = self.world.begin(self.skill, self.args)

    def update(self):
        return self.world.poll(self.call)

    def terminate(self, new_status):
        if new_status == Status.INVALID and self.status == Status.RUNNING and self.call is not None:
            if self.call.active:
                self.world.cancel(self.call)


def factories(world, module):
    def skill(name):
        arity = world.skills[name]["arity"]

        def make(*args):
            if len(args) != arity:
                raise AssertionError(f"skill {label(name, args)} created with {len(args)} arguments; it takes {arity}")
            return WorldSkill(world, name, args)

        return make

    def condition(name):
        return lambda *args: world.holds(name, args)

    for name in module.SKILLS:
        if name not in world.skills:
            raise AssertionError(f"the module uses skill {name}, which the model does not declare")
    for name in module.CONDITIONS:
        if name not in world.conditions:
            raise AssertionError(f"the module uses condition {name}, which the model does not declare")
    return (
        {name: skill(name) for name in module.SKILLS},
        {name: condition(name) for name in module.CONDITIONS},
    )


def run(request):
    module = load(request["run"])
    world = World(request["world"], request["durations"], request["default_duration"], request["failures"])
    # py_trees' Timeout and the module's Backoff read time.monotonic(): make it the world's clock.
    time.monotonic = world.clock
    skills, conditions = factories(world, module)
    tree = module.create_tree(skills, conditions)
    if not isinstance(tree, py_trees.trees.BehaviourTree):
        raise AssertionError(f"create_tree returned {type(tree).__name__}, not a BehaviourTree")
    statuses = []
    stop = request["stop"]
    while len(statuses) < request["max_ticks"]:
        tree.tick()
        status = tree.root.status
        statuses.append(status.name)
        if stop == "success" and status == Status.SUCCESS:
            break
        if stop == "completed" and status in (Status.SUCCESS, Status.FAILURE):
            break
        if len(statuses) >= request["max_ticks"]:
            break
        world.tick += 1
    during = len(world.events)
    tree.root.stop(Status.INVALID)
    return {
        "events": world.events,
        "during_ticks": during,
        "statuses": statuses,
        "overlaps": world.overlaps,
        "facts": sorted(label(name, args) for name, args in world.facts),
    }


class Stub(py_trees.behaviour.Behaviour):
    def update(self):
        return Status.RUNNING


def describe(node):
    """`Selector(memory=False)`, `Retry(num_failures=3)/RetryWithBackoff`, `Behaviour/Condition`."""
    own = type(node)
    base = next(cls for cls in own.__mro__ if cls.__module__.startswith("py_trees."))
    text = base.__name__
    if isinstance(node, (py_trees.composites.Sequence, py_trees.composites.Selector)):
        text += f"(memory={node.memory})"
    elif isinstance(node, py_trees.decorators.Retry):
        text += f"(num_failures={node.num_failures})"
    elif isinstance(node, py_trees.decorators.Timeout):
        text += f"(duration={node.duration!r})"
    elif hasattr(node, "seconds"):
        text += f"(seconds={node.seconds!r})"
    if own is not base:
        text += "/" + ("Skill" if own is Stub else own.__name__)
    return text


def outline(request):
    module = load(request["outline"])
    skills = {name: (lambda *args: Stub("stub")) for name in module.SKILLS}
    conditions = {name: (lambda *args: False) for name in module.CONDITIONS}
    tree = module.create_tree(skills, conditions)
    lines = []
    stack = [(tree.root, 0)]
    while stack:
        node, depth = stack.pop()
        lines.append("    " * depth + describe(node) + " " + node.name)
        for child in reversed(node.children):
            stack.append((child, depth + 1))
    # One tick, so a module that builds but cannot tick is caught too.
    tree.tick()
    return {"outline": "".join(line + "\n" for line in lines), "nodes": len(lines)}


def errors(request):
    """What create_tree raises for factories that break its contract (None: it raised nothing)."""
    module = load(request["errors"])
    skills = {name: (lambda *args: Stub("stub")) for name in module.SKILLS}
    conditions = {name: (lambda *args: False) for name in module.CONDITIONS}
    found = {}

    def attempt(key, skills, conditions):
        try:
            module.create_tree(skills, conditions)
            found[key] = None
        except Exception as error:
            found[key] = type(error).__name__ + ": " + str(error)

    attempt("valid", skills, conditions)
    attempt("missing", {}, {})
    if module.SKILLS:
        first = sorted(module.SKILLS)[0]
        attempt("not_a_behaviour", {**skills, first: lambda *args: 42}, conditions)
        attempt("not_callable", {**skills, first: "not a factory"}, conditions)
        shared = Stub("shared")
        attempt("shared", {name: (lambda *args: shared) for name in module.SKILLS}, conditions)
    return {"errors": found}


def main():
    with open(sys.argv[1], encoding="utf-8") as file:
        job = json.load(file)
    real_monotonic = time.monotonic
    answers = []
    for request in job:
        try:
            if "run" in request:
                answer = run(request)
            elif "errors" in request:
                answer = errors(request)
            else:
                answer = outline(request)
            answer["error"] = None
        except Exception:
            answer = {"error": traceback.format_exc()}
        finally:
            time.monotonic = real_monotonic
        answers.append(answer)
    json.dump({"py_trees": py_trees.version.__version__, "answers": answers}, sys.stdout)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
