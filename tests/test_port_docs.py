"""Every LeafSystem documents its ports in a ``.. pydrake_system::`` block, and the block names the
ports the system declares."""

import ast
import inspect
import re
from pathlib import Path

from pydrake.systems.framework import Diagram, LeafSystem

from airhockey.diagrams.harness.evaluation import MakeTaskWorld
from airhockey.diagrams.match_diagram import MakeMatchDiagram
from airhockey.diagrams.scenario import load_scenario
from airhockey.systems.noise_injector import NoiseModel

SYSTEMS = Path(__file__).resolve().parent.parent / "systems"
# Files another change owns for now; their blocks are still to be written.
WITHOUT_BLOCK = set()


def documented_ports(cls) -> tuple[set, set] | None:
    doc = inspect.getdoc(cls) or ""
    if ".. pydrake_system::" not in doc:
        return None
    ports = {"input_ports": set(), "output_ports": set()}
    current = None
    for line in doc.split(".. pydrake_system::", 1)[1].splitlines():
        text = line.strip()
        if text.rstrip(":") in ports:
            current = ports[text.rstrip(":")]
        elif text.startswith("- ") and current is not None:
            current.add(re.sub(r"\s*\(.*\)$", "", text[2:]).strip())
        elif text and not text.startswith("name:"):
            current = None
    return ports["input_ports"], ports["output_ports"]


def leaf_systems(diagram):
    for system in diagram.GetSystems():
        if isinstance(system, Diagram):
            yield from leaf_systems(system)
        else:
            yield system


def test_every_leaf_system_class_has_a_port_block():
    missing = []
    for path in sorted(SYSTEMS.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef) and node.bases:
                module = __import__(f"airhockey.systems.{path.stem}", fromlist=[node.name])
                cls = getattr(module, node.name)
                if isinstance(cls, type) and issubclass(cls, LeafSystem) and node.name not in WITHOUT_BLOCK:
                    if ".. pydrake_system::" not in (inspect.getdoc(cls) or ""):
                        missing.append(f"{path.name}: {node.name}")
    assert not missing, missing


def test_port_blocks_name_the_declared_ports():
    diagrams = [
        MakeMatchDiagram(load_scenario("iiwa_vs_iiwa"), {"home": "hierarchical", "away": "baseline"})[0].diagram,
        MakeTaskWorld("iiwa", NoiseModel(), opponent=True)[0].diagram,
    ]
    declared = {}
    for diagram in diagrams:
        for system in leaf_systems(diagram):
            cls = type(system)
            if not cls.__module__.startswith("airhockey.") or cls.__name__ in WITHOUT_BLOCK:
                continue
            ins, outs = declared.setdefault(cls, (set(), set()))
            ins.update(system.get_input_port(i).get_name() for i in range(system.num_input_ports()))
            outs.update(system.get_output_port(i).get_name() for i in range(system.num_output_ports()))
    assert len(declared) >= 15
    wrong = {}
    for cls, (ins, outs) in declared.items():
        block = documented_ports(cls)
        if block != (ins, outs):
            wrong[cls.__name__] = {"declared": (sorted(ins), sorted(outs)), "documented": block}
    assert not wrong, wrong
