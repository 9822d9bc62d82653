"""Pinocchio's side of tests/pinocchio.rs.

usage: check.py URDF OURS.json

OURS.json (written by tests/pinocchio.rs) holds our model's exact parameters, the 1,000 seeded
states and graspcue_model::panda's results on each. This script

1. regenerates the states (splitmix64, model/benches/support/states.rs) and checks they are the
   inputs it was given;
2. loads URDF with Pinocchio and checks it is our model: the tree (7 revolute-z joints
   panda_joint1..7 in a chain, two prismatic finger joints), the joint placements, the link
   inertias (links 1..6 and link 7 alone, the palm, the fingers), the frames panda_link8,
   panda_hand and panda_hand_tcp on joint 7; then locks the finger joints at half our opening
   (pinocchio.buildReducedModel), which merges hand and fingers into joint 7's body as our model
   does, and checks that merged inertia against ours. The URDF prints 9 decimals (each number
   within 5e-10 of ours), so these checks hold to 1e-9 and no better; forward kinematics on the
   URDF model as loaded, where those errors add up along the chain of ten transforms, is
   checked to URDF_FK_TOLERANCE = 1e-8;
3. overwrites the reduced model's placements, inertias and frame placements with our exact
   (full double precision) parameters, so that the comparison measures the algorithms, not the
   printing, and compares on every state, to TOLERANCE:
   - poses: every frame's world pose (data.oMf, names as ours: panda_link1..7, panda_link8,
     panda_hand, panda_hand_tcp);
   - jacobians: every frame's 6x7 Jacobian, linear rows first, axes of the world frame, at the
     frame's origin: Pinocchio's LOCAL_WORLD_ALIGNED (its WORLD Jacobian is the velocity of the
     point at the world origin; checked against ours by v_O = v_p - w x p for the TCP);
   - rnea: pinocchio.rnea against our rnea (neither has friction);
   - crba: the full symmetric M (Pinocchio fills the upper triangle; symmetrised here);
   - aba_vs_forward_dynamics: pinocchio.aba against our forward_dynamics (CRBA + Cholesky) given
     tau + friction(qd), i.e. M^-1 (tau - c - g);
   - aba_vs_aba: pinocchio.aba against our aba.
   Each error is max |ours - pinocchio| over the quantity's entries divided by
   max(1, max |pinocchio|): absolute for quantities of magnitude up to 1 (poses, Jacobians),
   relative to the case's largest entry above (torques up to ~100 N m, M up to ~3 kg m^2,
   accelerations up to ~10^3 rad/s^2, whose last bits are worth ~1e-13 of it).

Prints progress and the worst case of each quantity on stderr, and one JSON line on stdout:
{"cases": N, "max_error": {...}, "urdf_as_loaded": {...}}. Exits 1 on any disagreement, 2 when
pinocchio cannot be imported or the input is malformed.
"""

import json
import sys


def fail(message, code=1):
    print(f"check.py: {message}", file=sys.stderr)
    sys.exit(code)


try:
    import numpy as np
    import pinocchio as pin
except ImportError as e:  # nothing skips: the oracle must run
    fail(
        f"cannot import pinocchio ({e}); install the PyPI package `pin` "
        "(scripts/test puts it into ~/.cache/graspcue-venv)",
        2,
    )

MASK = (1 << 64) - 1
URDF_FK_TOLERANCE = 1e-8


def splitmix64_states(seed, count, limits):
    """model/benches/support/states.rs, line by line (Python floats are IEEE doubles)."""
    x = seed
    q_min, q_max, dq_max, ddq_max, tau_max = limits

    def unit():
        nonlocal x
        x = (x + 0x9E3779B97F4A7C15) & MASK
        z = x
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
        z ^= z >> 31
        return (z >> 11) * (1.0 / (1 << 53))

    out = []
    for _ in range(count):
        q = [q_min[j] + unit() * (q_max[j] - q_min[j]) for j in range(7)]
        qd = [(2.0 * unit() - 1.0) * dq_max[j] for j in range(7)]
        qdd = [(2.0 * unit() - 1.0) * ddq_max[j] for j in range(7)]
        tau = [(2.0 * unit() - 1.0) * tau_max[j] for j in range(7)]
        out.append((q, qd, qdd, tau))
    return out


def se3(flat):
    return pin.SE3(np.array(flat[:9]).reshape(3, 3), np.array(flat[9:]))


def inertia(d):
    return pin.Inertia(d["mass"], np.array(d["com"]), np.array(d["inertia"]).reshape(3, 3))


def se3_error(a, b):
    return float(
        max(np.abs(a.rotation - b.rotation).max(), np.abs(a.translation - b.translation).max())
    )


def inertia_error(a, b):
    """Largest difference of the 6x6 spatial inertias (mass, first moment, rotational)."""
    return float(np.abs(a.matrix() - b.matrix()).max())


def scaled(ours, theirs):
    ours = np.asarray(ours, dtype=float)
    theirs = np.asarray(theirs, dtype=float)
    return float(np.abs(ours - theirs).max() / max(1.0, np.abs(theirs).max()))


def main():
    if len(sys.argv) != 3:
        fail("usage: check.py URDF OURS.json", 2)
    urdf, ours_path = sys.argv[1], sys.argv[2]
    try:
        with open(ours_path) as f:
            ours = json.load(f)
        model_j = ours["model"]
        cases = ours["cases"]
        gen = ours["generator"]
        tol = float(ours["tolerance"])
    except (OSError, ValueError, KeyError) as e:
        fail(f"cannot read {ours_path}: {e}", 2)

    # 1. The states are the shared generator's.
    limits = tuple(model_j[k] for k in ("q_min", "q_max", "dq_max", "ddq_max", "tau_max"))
    regenerated = splitmix64_states(gen["seed"], gen["count"], limits)
    if len(regenerated) != len(cases):
        fail(f"{len(cases)} cases, the generator gives {len(regenerated)}")
    for k, (case, expect) in enumerate(zip(cases, regenerated)):
        for name, values in zip(("q", "qd", "qdd", "tau"), expect):
            if case[name] != values:
                fail(f"case {k}: {name} is not the splitmix64 state ({case[name]} vs {values})")

    # 2. The URDF describes our model.
    full = pin.buildModelFromUrdf(urdf)
    urdf_report = {}
    names = list(full.names)
    want_names = ["universe"] + [f"panda_joint{i}" for i in range(1, 8)] + [
        "panda_finger_joint1",
        "panda_finger_joint2",
    ]
    if names != want_names:
        fail(f"URDF joints {names}, expected {want_names}")
    for i in range(1, 8):
        if full.joints[i].shortname() != "JointModelRZ":
            fail(f"{names[i]} is {full.joints[i].shortname()}, expected a revolute joint about z")
        if full.parents[i] != i - 1:
            fail(f"{names[i]}'s parent is joint {full.parents[i]}, expected {i - 1}")
    # The fingers: prismatic along +y (left) and -y (right) of the hand, on joint 7.
    for i in (8, 9):
        if full.parents[i] != 7:
            fail(f"{names[i]} is not on panda_joint7")
        if full.joints[i].shortname() not in ("JointModelPY", "JointModelPrismaticUnaligned"):
            fail(f"{names[i]} is {full.joints[i].shortname()}, expected prismatic along y")
    worst = 0.0
    for i in range(1, 8):
        worst = max(worst, se3_error(full.jointPlacements[i], se3(model_j["dh"][i - 1]["placement"])))
    urdf_report["joint_placements"] = worst
    if worst > 1e-9:
        fail(f"URDF joint placements differ from our DH rows by {worst:e}")
    # Links 1..6 and link 7 of the arm alone: the identified parameters, exactly as printed.
    worst = 0.0
    for i in range(1, 7):
        worst = max(worst, inertia_error(full.inertias[i], inertia(model_j["links"][i - 1])))
    # The full model's joint 7 carries link 7 and the palm (panda_hand, on fixed joints).
    link7_from_hand = se3(model_j["link7_from"]["panda_hand"])
    arm7_and_palm = inertia(model_j["link7_arm_only"]) + link7_from_hand.act(inertia(model_j["palm"]))
    worst = max(worst, inertia_error(full.inertias[7], arm7_and_palm))
    for i, finger in ((8, 0), (9, 1)):
        worst = max(worst, inertia_error(full.inertias[i], inertia(model_j["fingers"][finger])))
    fid = {}
    for name in ("panda_link8", "panda_hand", "panda_hand_tcp"):
        if not full.existFrame(name):
            fail(f"URDF has no frame {name}")
        fid[name] = full.getFrameId(name)
        frame = full.frames[fid[name]]
        if frame.parentJoint != 7:
            fail(f"frame {name} is on joint {frame.parentJoint}, expected panda_joint7")
        worst = max(worst, se3_error(frame.placement, se3(model_j["link7_from"][name])))
    # Lock the fingers at half our opening each: hand and fingers merge into joint 7's body.
    q_lock = np.zeros(full.nq)
    q_lock[7:] = model_j["finger_q"]
    reduced = pin.buildReducedModel(full, [8, 9], q_lock)
    if reduced.nq != 7 or list(reduced.names) != want_names[:8]:
        fail(f"reduced model has nq {reduced.nq}, joints {list(reduced.names)}")
    worst = max(worst, inertia_error(reduced.inertias[7], inertia(model_j["links"][6])))
    urdf_report["inertias_and_frames"] = worst
    if worst > 1e-9:
        fail(f"URDF inertias or frames differ from our model by {worst:e}")
    if np.abs(reduced.gravity.linear - np.array(model_j["gravity"])).max() != 0.0:
        fail(f"gravity {reduced.gravity.linear}, ours {model_j['gravity']}")
    for name, value in (
        ("lowerPositionLimit", model_j["q_min"]),
        ("upperPositionLimit", model_j["q_max"]),
        ("velocityLimit", model_j["dq_max"]),
        ("effortLimit", model_j["tau_max"]),
    ):
        if np.abs(getattr(reduced, name) - np.array(value)).max() > 1e-12:
            fail(f"URDF {name} {getattr(reduced, name)}, ours {value}")
    if np.abs(reduced.armature).max() != 0.0:
        fail("URDF gives the joints armature, our model has none")

    # 3. The same model with our exact parameters.
    exact = reduced.copy()
    for i in range(1, 8):
        exact.jointPlacements[i] = se3(model_j["dh"][i - 1]["placement"])
        exact.inertias[i] = inertia(model_j["links"][i - 1])
    frame_names = model_j["frames"]
    frame_ids = []
    for name in frame_names:
        if not exact.existFrame(name):
            fail(f"no frame {name} in the reduced model")
        frame_ids.append(exact.getFrameId(name))
    for name in ("panda_link8", "panda_hand", "panda_hand_tcp"):
        exact.frames[exact.getFrameId(name)].placement = se3(model_j["link7_from"][name])
    tcp = frame_ids[frame_names.index("panda_hand_tcp")]

    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    max_error = {
        k: 0.0
        for k in (
            "poses",
            "jacobians",
            "jacobian_world_convention",
            "rnea",
            "crba",
            "aba_vs_forward_dynamics",
            "aba_vs_aba",
        )
    }
    worst_case = {k: -1 for k in max_error}
    loaded = {k: 0.0 for k in ("poses", "jacobians", "rnea", "crba", "aba")}
    d_exact = exact.createData()
    d_loaded = reduced.createData()

    def note(table, key, err, k=None):
        if err > table[key]:
            table[key] = err
            if k is not None:
                worst_case[key] = k

    for k, case in enumerate(cases):
        q = np.array(case["q"])
        qd = np.array(case["qd"])
        qdd = np.array(case["qdd"])
        tau = np.array(case["tau"])
        for model, data, table, exact_model in (
            (exact, d_exact, max_error, True),
            (reduced, d_loaded, loaded, False),
        ):
            idx = k if exact_model else None
            pin.forwardKinematics(model, data, q)
            pin.updateFramePlacements(model, data)
            err = 0.0
            for f, flat in zip(frame_ids, case["poses"]):
                err = max(err, scaled(flat, np.concatenate([data.oMf[f].rotation.ravel(), data.oMf[f].translation])))
            note(table, "poses", err, idx)
            err = 0.0
            for f, flat in zip(frame_ids, case["jacobians"]):
                jac = pin.computeFrameJacobian(model, data, q, f, lwa)
                err = max(err, scaled(np.array(flat).reshape(6, 7), jac))
            note(table, "jacobians", err, idx)
            if exact_model:
                # Pinocchio's WORLD Jacobian: the velocity of the point at the world origin.
                jw = pin.computeFrameJacobian(model, data, q, tcp, pin.ReferenceFrame.WORLD)
                j_ours = np.array(case["jacobians"][frame_ids.index(tcp)]).reshape(6, 7)
                p = data.oMf[tcp].translation
                lin_at_origin = j_ours[:3] - np.cross(j_ours[3:].T, p).T
                note(table, "jacobian_world_convention", scaled(np.vstack([lin_at_origin, j_ours[3:]]), jw), idx)
            note(table, "rnea", scaled(case["rnea"], pin.rnea(model, data, q, qd, qdd)), idx)
            m = np.array(pin.crba(model, data, q))
            m = np.triu(m) + np.triu(m, 1).T
            note(table, "crba", scaled(np.array(case["crba"]).reshape(7, 7), m), idx)
            a = np.array(pin.aba(model, data, q, qd, tau))
            if exact_model:
                note(table, "aba_vs_forward_dynamics", scaled(case["forward_dynamics"], a), idx)
                note(table, "aba_vs_aba", scaled(case["aba"], a), idx)
            else:
                note(table, "aba", scaled(case["aba"], a))
        if (k + 1) % 250 == 0:
            print(f"check.py: {k + 1} cases compared", file=sys.stderr)

    print(f"check.py: {len(cases)} cases, tolerance {tol:e} (absolute up to 1, relative above)", file=sys.stderr)
    print(f"check.py: URDF vs our parameters: {urdf_report}", file=sys.stderr)
    for key, err in max_error.items():
        print(f"check.py: {key:26s} max error {err:.3e} (case {worst_case[key]})", file=sys.stderr)
    print(
        f"check.py: on the URDF as loaded (9 printed decimals; poses checked to {URDF_FK_TOLERANCE:e}, "
        "the rest for information): "
        + ", ".join(f"{k} {v:.3e}" for k, v in loaded.items()),
        file=sys.stderr,
    )
    print(json.dumps({"cases": len(cases), "max_error": max_error, "urdf": urdf_report, "urdf_as_loaded": loaded}))
    bad = [k for k, v in max_error.items() if not v <= tol]
    if not loaded["poses"] <= URDF_FK_TOLERANCE:
        bad.append(f"poses on the URDF as loaded ({loaded['poses']:e} > {URDF_FK_TOLERANCE:e})")
    if bad:
        fail("disagreement beyond tolerance: " + ", ".join(f"{b} (worst case {worst_case.get(b, '?')})" for b in bad))


if __name__ == "__main__":
    main()
