"""The command line of DBSPlan (`./dbsplan run|validate|info|mesh`).

The launcher script handles set-up, building and tests; everything that
works on plans and images lives here so it can be used from Python too.
Exit codes: 0 success, 1 a stage failed, 2 bad case file or arguments.
"""
import argparse
import sys
from pathlib import Path

from .case import CaseError, load_case


def _run(args) -> int:
    try:
        case = load_case(args.case)
    except CaseError as error:
        print(f"dbsplan: error: {error}", file=sys.stderr)
        return 2
    from .pipeline import Plan, PipelineError
    from .report import write_report
    outdir = Path(args.output) if args.output else Path("out") / case.name
    plan = Plan(case, outdir, show_progress=not args.quiet)
    try:
        summary = plan.run()
    except PipelineError as error:
        print(f"dbsplan: error: {error}", file=sys.stderr)
        return 1
    report = write_report(summary)
    if not args.quiet:
        print(f"dbsplan: {len(summary.stages)} stages in {summary.seconds:.1f} s; "
              f"report: {report}")
        for name, path in summary.outputs.items():
            print(f"  {name}: {path}")
    return 0


def _mesh(args) -> int:
    """Only the mesh output of a case: mesh.mesh, mesh.vtu, mesh_quality.md/.json
    and mesh.png in OUTDIR (report.md is left alone)."""
    try:
        case = load_case(args.case)
    except CaseError as error:
        print(f"dbsplan: error: {error}", file=sys.stderr)
        return 2
    if not case.has_labels:
        print(f"dbsplan: error: {args.case}: meshing needs inputs.reference_labels or inputs.phantom",
              file=sys.stderr)
        return 2
    from .pipeline import Plan, PipelineError
    case.outputs = ["mesh"]
    outdir = Path(args.output) if args.output else Path("out") / case.name
    plan = Plan(case, outdir, show_progress=not args.quiet)
    try:
        summary = plan.run()
    except PipelineError as error:
        print(f"dbsplan: error: {error}", file=sys.stderr)
        return 1
    if not args.quiet:
        print(f"dbsplan: mesh in {summary.seconds:.1f} s")
        for name, path in summary.outputs.items():
            print(f"  {name}: {path}")
    return 0


def _validate(args) -> int:
    try:
        case = load_case(args.case)
    except CaseError as error:
        print(f"dbsplan: error: {error}", file=sys.stderr)
        return 2
    from .pipeline import Plan
    stages = Plan(case, Path("."), show_progress=False).needed()
    print(f"{args.case}: valid; outputs {', '.join(case.outputs)}; stages {', '.join(stages)}")
    return 0


def _info(args) -> int:
    from . import imageio
    status = 0
    for name in args.images:
        try:
            meta = {}
            image = imageio.read_image(name, meta)
        except imageio.ImageIOError as error:
            print(f"dbsplan: error: {error}", file=sys.stderr)
            status = 2
            continue
        affine = imageio.voxel_to_world(image)
        print(f"{name}:")
        print(f"  voxels     {' x '.join(str(d) for d in image.GetDimensions())}, "
              f"{image.GetNumberOfScalarComponents()} component(s) of {image.GetScalarTypeAsString()}")
        print(f"  spacing    {' '.join(f'{s:g}' for s in image.GetSpacing())} mm")
        print(f"  range      {image.GetScalarRange()[0]:g} .. {image.GetScalarRange()[1]:g}")
        print(f"  geometry   from {meta['orientation']}; voxel to world (RAS mm):")
        for row in affine[:3]:
            print("             " + "  ".join(f"{v:10.4f}" for v in row))
    return status


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="dbsplan", description="Deep brain stimulation planning on VTK.")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run a case file and write its outputs and report.md",
                         description="Validate CASE fully, then run only the stages its outputs "
                                     "need and write them, with report.md, into OUTDIR.")
    run.add_argument("case", metavar="CASE.json")
    run.add_argument("-o", "--output", metavar="OUTDIR", help="output folder (default out/<case name>)")
    run.add_argument("-q", "--quiet", action="store_true", help="no progress output")
    run.set_defaults(func=_run)

    validate = sub.add_parser("validate", help="check a case file without running it",
                              description="Validate CASE and list the stages a run would build.")
    validate.add_argument("case", metavar="CASE.json")
    validate.set_defaults(func=_validate)

    mesh = sub.add_parser("mesh", help="mesh a case's brain and leads and write the quality report",
                          description="Run the stages the mesh needs (labels, lead voxelization, "
                                      "CGAL meshing) and write mesh.mesh, mesh.vtu, mesh_quality.md, "
                                      "mesh_quality.json and mesh.png into OUTDIR.")
    mesh.add_argument("case", metavar="CASE.json")
    mesh.add_argument("-o", "--output", metavar="OUTDIR", help="output folder (default out/<case name>)")
    mesh.add_argument("-q", "--quiet", action="store_true", help="no progress output")
    mesh.set_defaults(func=_mesh)

    info = sub.add_parser("info", help="print the size and world geometry of images",
                          description="Print voxels, spacing, range and voxel-to-world matrix.")
    info.add_argument("images", metavar="IMAGE", nargs="+")
    info.set_defaults(func=_info)

    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
