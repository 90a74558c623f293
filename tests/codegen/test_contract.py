"""The header and manifest state the whole contract: the compiled-in constants (gravity,
tool frame, friction, M, B, K, posture impedance) checked against the spec file and the
URDF read here independently (yaml.safe_load, xml.etree, numpy), the calling rules
(aliasing, stack) and what each batch argument's stride is.

Tolerance for the tool frame: impgen composes placements with correctly rounded sums and
products (impgen.exact), numpy here with plain double arithmetic over two or three
transforms, so they differ by a few ulp of 1: 1e-12 absolute leaves that, plus the spec's
snap_angles (an angle the spec takes as exactly pi/2 moves the frame by less than it).
"""

import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import yaml

from impgen.spec import read as spec_mod
from impgen.spec.sources import resolve

from support.cases import ROOT, tiered

SPECS = sorted((ROOT / "specs").glob("*.yaml"))


def _files(path):
    """The spec, manifest and header of the committed generated/ (which
    tests/codegen/test_codegen.py::test_committed_generated_is_current proves current)."""
    spec = spec_mod.load(path)
    folder = ROOT / "generated" / spec.name
    return (spec, json.loads((folder / f"{spec.name}.json").read_text(encoding="utf-8")),
            (folder / f"{spec.name}.h").read_text(encoding="utf-8"))


def _rot(axis, a):
    c, s = np.cos(a), np.sin(a)
    i, j = {"x": (1, 2), "y": (2, 0), "z": (0, 1)}[axis]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def _pose(xyz=(0, 0, 0), rpy=(0, 0, 0)):
    """URDF origin: translation xyz, rotation Rz(yaw)·Ry(pitch)·Rx(roll)."""
    T = np.eye(4)
    T[:3, :3] = _rot("z", rpy[2]) @ _rot("y", rpy[1]) @ _rot("x", rpy[0])
    T[:3, 3] = xyz
    return T


def _urdf_tool(doc, spec_path):
    """The tip frame in the last movable joint's child link: the fixed joints' origins
    composed from that link down to the tip, read from the URDF with xml.etree."""
    root = ET.parse(resolve(doc["urdf"], spec_path.parent)).getroot()
    by_child = {j.find("child").get("link"): j for j in root.findall("joint")}
    T, link = np.eye(4), doc["tip"]
    while by_child[link].get("type") == "fixed":
        j = by_child[link]
        o = j.find("origin")
        nums = (lambda key: [float(v) for v in (o.get(key) or "0 0 0").split()]) if (
            o is not None) else (lambda key: [0.0, 0.0, 0.0])
        T = _pose(nums("xyz"), nums("rpy")) @ T
        link = j.find("parent").get("link")
    return T


def _yaml_tool(doc):
    """The spec's tool placement, after the last joint's fixed DH part for a classic DH
    joint (Rz(theta)·Tz(d)·Tx(a)·Rx(alpha), the motion about z coming first)."""
    tool = doc.get("tool", {})
    T = _pose(tool.get("xyz", (0, 0, 0)), tool.get("rpy", (0, 0, 0)))
    dh = doc["joints"][-1].get("dh")
    if dh and dh.get("convention") == "classic":
        post = np.eye(4)
        post[:3, :3] = _rot("z", dh["theta"]) @ _rot("x", dh["alpha"])
        post[:3, 3] = _rot("z", dh["theta"]) @ np.array([dh["a"], 0.0, dh["d"]])
        T = post @ T
    return T


def _gain(value, m, task=None):
    """A spec's M, B or K as the manifest writes it: a matrix, or the nonlinear form."""
    if isinstance(value, dict) and set(value) == {"m", "I"}:  # eq. (8): diag(m·1, I·1)
        return np.diag([value["m"]] * task.linear + [value["I"]] * task.angular).tolist()
    if isinstance(value, dict):
        kind = next(iter(value))
        exprs = value[kind]
        return {"kind": kind, "expressions": [exprs] if isinstance(exprs, str) else exprs}
    if any(isinstance(v, str) for v in np.ravel(np.array(value, dtype=object))):
        return {"kind": "matrix"}
    a = np.array(value, dtype=float)
    if a.ndim == 0:
        a = np.full(m, float(a))
    return np.diag(a).tolist() if a.ndim == 1 else a.tolist()


@pytest.mark.parametrize("path", tiered(SPECS, quick=("planar2",)))
def test_manifest_states_the_compiled_in_constants(path):
    spec, manifest, _ = _files(path)
    doc = yaml.safe_load(path.read_text())
    assert manifest["gravity"] == [float(g) for g in doc["gravity"]]
    # the impedance as the spec writes it (diagonal lists become matrices)
    runtime = doc.get("impedance", {}).get("runtime", [])
    for key in "MBK":
        got = manifest["impedance"][key]
        if key in runtime:
            assert got == "runtime"
        elif key not in doc["impedance"]:
            assert got is None
        else:
            want = _gain(doc["impedance"][key], spec.m, spec.task)
            if isinstance(want, dict) and want["kind"] == "matrix":
                assert got["kind"] == "matrix"
            else:
                assert got == want, key
    # friction: the spec's own entries, or the URDF's <dynamics damping friction>
    if "urdf" in doc:
        root = ET.parse(resolve(doc["urdf"], path.parent)).getroot()
        dyn = {j.get("name"): j.find("dynamics") for j in root.findall("joint")}
        want = [(float(dyn[j.name].get("damping", 0)) if dyn[j.name] is not None else 0.0,
                 float(dyn[j.name].get("friction", 0)) if dyn[j.name] is not None else 0.0)
                for j in spec.joints]
        T_want = _urdf_tool(doc, path)
    else:
        want = [(j.get("friction", {}).get("viscous", 0.0), j.get("friction", {}).get("coulomb", 0.0))
                for j in doc["joints"]]
        T_want = _yaml_tool(doc)
    got = [(f["viscous"], f["coulomb"]) for f in manifest["friction"]]
    assert got == want
    assert [f["joint"] for f in manifest["friction"]] == [j.name for j in spec.joints]
    tool = manifest["tool"]
    assert tool["link_of"] == spec.joints[-1].name
    atol = 1e-12 + spec.snap_angles  # a snapped angle (pi/2 for 1.57079632679) moves by less
    np.testing.assert_allclose(tool["xyz"], T_want[:3, 3], rtol=0, atol=atol)
    np.testing.assert_allclose(tool["rotation"], T_want[:3, :3], rtol=0, atol=atol)
    if "null_space" in doc:
        ns = manifest["null_space"]
        assert ns["q_rest"] == [float(v) for v in doc["null_space"]["q_rest"]]
        assert ns["K"] == _gain(doc["null_space"]["K"], spec.n)
    else:
        assert "null_space" not in manifest


@pytest.mark.parametrize("path", tiered(SPECS, quick=("planar2",)))
def test_header_states_the_contract(path):
    spec, manifest, header = _files(path)
    top = header[:header.index("*/")]
    flat = " ".join(line.lstrip(" *") for line in top.splitlines())
    assert "Gravity (base frame): (" + ", ".join(repr(float(g)) for g in spec.gravity) in flat
    assert f"Tool frame, in the moving frame of joint {spec.joints[-1].name}" in flat
    assert "Joint friction" in flat and "End-point impedance: M = " in flat
    assert "No output may overlap an input or another output" in flat
    for key in "MBK":
        value = manifest["impedance"][key]
        if isinstance(value, list) and not np.count_nonzero(
                np.array(value) - np.diag(np.diag(value))):
            assert f"{key} = diag(" + ", ".join(repr(float(v)) for v in np.diag(value)) in flat
    blocks = header.split("/* " + spec.name + "_")
    for fn in manifest["functions"]:
        block = next(b for b in blocks if b.startswith(fn["law"] + ":"))
        words = " ".join(line.lstrip(" *") for line in block.splitlines())
        assert f"Stack: at most {fn['work_bytes']} bytes" in words, fn["name"]
        if "wraps" in fn:  # the stateful step: one state, no batch (tests/law/test_step.py)
            continue
        batch = next(b for b in blocks if b.startswith(fn["law"] + "_batch:"))
        batch = " ".join(line.lstrip(" *") for line in batch.splitlines())
        strides = ", ".join(f"{a['name']} + i*{int(np.prod(a['shape']))}"
                            for a in fn["inputs"] + fn["outputs"])
        assert f"state i reads and writes {strides};" in batch, fn["name"]


@pytest.mark.cc
def test_batch_strides_are_what_the_header_says(tmp_path):
    """Three states through planar2_impedance_batch, laid out as the header's strides
    say, give the three single calls' results (so the comment is the layout)."""
    from impgen import load

    ctl = load(ROOT / "specs" / "planar2.yaml", out_dir=tmp_path)
    flat = " ".join(line.lstrip(" *") for line in (tmp_path / "planar2.h").read_text()
                    .splitlines())
    assert ("planar2_impedance_batch: the same for count states stored one after another: "
            "each argument holds count arrays of its own size, so state i reads and writes "
            "q + i*2, qd + i*2, x0 + i*2, v0 + i*2, f_int + i*2, tau + i*2;") in flat
    rng = np.random.default_rng(7)
    q, qd = rng.uniform(-1, 1, (3, 2)), rng.uniform(-1, 1, (3, 2))
    x0, v0, f = rng.uniform(0.2, 0.6, (3, 2)), rng.uniform(-1, 1, (3, 2)), rng.normal(size=(3, 2))
    tau, status = ctl.impedance.batch(q, qd, x0, v0, f)
    for i in range(3):
        one, st = ctl.impedance.call(q[i], qd[i], x0[i], v0[i], f[i])
        assert st == status[i]
        assert np.array_equal(one, tau[i])
