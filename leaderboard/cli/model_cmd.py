"""crazyland model: write the fully resolved MJCF of a parameter set, or describe it."""

from __future__ import annotations

from leaderboard.cli.common import CLIError, check_outputs_apart, params_file, writable_file
from suite import model, params
from suite.io import atomic_write_text

NAME = "model"
HELP = "write the resolved MJCF (every constant written in) of a parameter set"


def add_arguments(p) -> None:
    p.add_argument("--params", default="cf2x_pybullet", help="parameter set name or .toml path")
    p.add_argument("--variant", default="full", choices=["full", "reference", "bare"])
    p.add_argument(
        "--model-version",
        type=int,
        default=model.DEFAULT_MODEL_VERSION,
        choices=model.MODEL_VERSIONS,
        help="model version (assets/crazyflie/CHANGELOG.md); 2 has only the full variant",
    )
    p.add_argument("-o", "--out", help="write the XML here (default: print a summary)")


def run(args) -> int:

    check_outputs_apart([("--params", params_file(args.params))], [("-o", args.out)])
    if args.out:
        writable_file(args.out, "-o")
    try:
        model.check_model_version(args.model_version, args.variant)
    except ValueError as e:
        raise CLIError(f"--variant {args.variant}: {e}") from None
    p = params.load(args.params)
    kw = {"variant": args.variant, "model_version": args.model_version}
    model.build_model(p, **kw)  # what MuJoCo refuses is a ParameterError
    xml = model.resolved_xml(p, **kw)
    if args.out:
        atomic_write_text(args.out, xml)
        print(
            f"wrote {args.out} ({p.name}, model {args.model_version}, "
            f"effects: {', '.join(sorted(p.effects))})"
        )
        print("note: loading it needs the crazyland.quadrotor plugin (import suite first)")
    else:
        print(f"{p.name} v{p.version} ({p.source}): {p.description}")
        print(
            f"  mass {p.mass_kg} kg, hover {p.hover_rotor_speed_rad_s:.1f} rad/s, "
            f"max {p.max_rotor_speed_rad_s:.1f} rad/s, motor tau {p.motor_tau_s} s"
        )
        print(f"  effects: {', '.join(sorted(p.effects))}")
    return 0
