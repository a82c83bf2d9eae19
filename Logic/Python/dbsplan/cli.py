"""The command line of DBSPlan (`./dbsplan run|solve|render|mesh|validate|info|convert|strip|register|reconstruct|plan|sweep`).

The launcher script handles set-up, building and tests; everything that
works on plans and images lives here so it can be used from Python too.
Exit codes: 0 success, 2 any error: a bad case file or argument, an
unreadable input, a failed stage. :func:`main` turns every
:class:`~dbsplan.errors.DBSPlanError` into one line on stderr.
"""
import argparse
import sys
from pathlib import Path

from . import dicom, imageio, planner, postop
from .case import load_case, snapshot_size
from .errors import DBSPlanError, ImageIOError
from .pipeline import Plan
from .registrationrun import run_register
from .report import write_report
from .runfolder import check_not_inputs
from .skullstrip import strip
from .sweep import run_sweep
from .sweepfile import load_sweep
from .vtkDBSFilters import vtkDBSSkullStrip


def _execute(case, args):
    """Runs the case's plan into OUTDIR; returns its summary."""
    outdir = Path(args.output) if args.output else Path("out") / case.name
    return Plan(case, outdir, show_progress=not args.quiet).run()


def _run(args) -> int:
    return _run_case(load_case(args.case), args)


def _run_case(case, args) -> int:
    summary = _execute(case, args)
    report = write_report(summary)
    summary.manifest.add({"report": report})
    if not args.quiet:
        print(f"dbsplan: {len(summary.stages)} stages in {summary.seconds:.1f} s; "
              f"report: {report}")
        for name, path in summary.outputs.items():
            print(f"  {name}: {path}")
    return 0


def _solve(args) -> int:
    """`dbsplan solve CASE`: the case's field outputs only (potential, |E|, VTA)."""
    case = load_case(args.case)
    if not any(c.state != "off" for lead in case.leads for c in lead.contacts):
        print("dbsplan: error: nothing to solve: the case has no lead with an active contact",
              file=sys.stderr)
        return 2
    case.outputs = ["field"]
    args.quiet = getattr(args, "quiet", False)
    return _run_case(case, args)


def _render(args) -> int:
    """The fused 3D picture of a case (fused.png) and nothing else."""
    case = load_case(args.case)
    if args.size is not None:
        case.snapshot_size = snapshot_size(args.size, "--size")
    case.outputs = ["fused"]
    summary = _execute(case, args)
    for note in summary.notes:
        print(f"dbsplan: note: {note}", file=sys.stderr)
    print(summary.outputs["fused"])
    return 0


def _mesh(args) -> int:
    """Only the mesh output of a case: mesh.mesh, mesh.vtu, mesh_quality.md/.json
    and mesh.png in OUTDIR (report.md is left alone)."""
    case = load_case(args.case)
    case.outputs = ["mesh"]
    summary = _execute(case, args)
    if not args.quiet:
        print(f"dbsplan: mesh in {summary.seconds:.1f} s")
        for name, path in summary.outputs.items():
            print(f"  {name}: {path}")
    return 0


def _validate(args) -> int:
    case = load_case(args.case)
    plan = Plan(case, Path("."), show_progress=False)
    stages = plan.check()
    print(f"{args.case}: valid; outputs {', '.join(case.outputs)}; stages {', '.join(stages)}")
    return 0


def _info(args) -> int:
    status = 0
    for name in args.images:
        try:
            if dicom.is_dicom_folder(name):  # a folder: its DICOM series
                print("\n".join(dicom.format_folder(dicom.scan(name))))
                continue
            meta = {}
            image = imageio.read_image(name, meta)
        except ImageIOError as error:  # said, and the next image is shown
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


def _convert(args) -> int:
    if not str(args.output).lower().endswith((".nii", ".nii.gz", ".vti")):
        raise ImageIOError(f"'{args.output}': output must end in .nii, .nii.gz or .vti")
    if args.series is not None and not dicom.is_dicom_folder(args.input):
        raise ImageIOError(f"'{args.input}': --series is for a DICOM folder, not a file")
    image = imageio.read_image(args.input, series=args.series)
    imageio.write_image(image, args.output)
    if not args.quiet:
        print(f"dbsplan: wrote {args.output}: {' x '.join(map(str, image.GetDimensions()))} "
              f"voxels of {image.GetScalarTypeAsString()}, spacing "
              f"{' '.join(f'{v:g}' for v in image.GetSpacing())} mm")
    return 0


def _strip(args) -> int:
    for path in [args.output] + ([args.masked] if args.masked else []):
        if not str(path).lower().endswith((".nii", ".nii.gz", ".vti")):
            print(f"dbsplan: error: '{path}': output must end in .nii, .nii.gz or .vti", file=sys.stderr)
            return 2
    outputs = [args.output] + ([args.masked] if args.masked else [])
    check_not_inputs(outputs, [("IN", Path(args.image))])
    if args.masked:
        check_not_inputs([args.masked], [("-o MASK", Path(args.output))])
    image = imageio.read_image(args.image)
    statistics = None
    if args.statistics:
        statistics = dict(zip(("ventricle_mean", "ventricle_sigma", "white_mean", "white_sigma"),
                              args.statistics))
    try:
        result = strip(image, statistics=statistics, keep_steps=bool(args.steps))
        imageio.write_image(result.mask, args.output)
        if args.masked:
            imageio.write_image(result.brain, args.masked)
        if args.steps:
            Path(args.steps).mkdir(parents=True, exist_ok=True)
            for number, step in result.steps.items():
                name = vtkDBSSkullStrip.GetStepName(number).split(" (")[0].replace(" ", "_")
                imageio.write_image(step, Path(args.steps) / f"step{number}_{name}.nii.gz")
    except DBSPlanError as error:
        # Said with the input it came from; main() prints it.
        raise type(error)(f"{args.image}: {error}") from None
    if not args.quiet:
        s = result.statistics
        print(f"dbsplan: brain {result.volume_ml:.0f} ml; thresholds [{result.low_threshold:.4g}, "
              f"{result.high_threshold:.4g}] (ventricles {s['ventricle_mean']:.4g} +- "
              f"{s['ventricle_sigma']:.3g}, white matter {s['white_mean']:.4g} +- "
              f"{s['white_sigma']:.3g}); {sum(result.step_seconds.values()):.2f} s")
        print(f"  mask: {args.output}" + (f"\n  brain: {args.masked}" if args.masked else ""))
    return 0


def _sweep(args) -> int:
    """`dbsplan sweep SWEEP.json -o OUTDIR`: every run of a sweep on Dask."""
    if args.workers is not None and args.scheduler:
        print("dbsplan: error: give --workers or --scheduler, not both", file=sys.stderr)
        return 2
    workers = 2 if args.workers is None else args.workers
    if not 0 <= workers <= 256:
        print(f"dbsplan: error: --workers {workers}: expected 0 (this process) to 256",
              file=sys.stderr)
        return 2
    sweep = load_sweep(args.sweep, args.output)
    summary = run_sweep(sweep, args.output, workers=workers, scheduler=args.scheduler,
                        show_progress=not args.quiet)
    if not args.quiet:
        print(f"dbsplan: {len(summary.rows)} runs ({summary.skipped} done earlier, "
              f"{summary.failed} failed), {summary.solves} FEM solves for "
              f"{summary.direct_equivalent} lead solves, {summary.seconds:.1f} s")
        print(f"  table: {summary.table}" + (f"\n  table: {summary.parquet}" if summary.parquet
                                            else "\n  (no results.parquet: pandas has no Parquet "
                                                 "engine; pyarrow is not a Debian 12 package)"))
    return 1 if summary.failed else 0


def _reconstruct(args) -> int:
    """`dbsplan reconstruct POSTOP_CT`: the implanted leads (dbsplan.postop)."""
    if args.series is not None and not dicom.is_dicom_folder(args.ct):
        raise ImageIOError(f"'{args.ct}': --series is for a DICOM folder, not a file")
    result = postop.run(args.ct, args.output, args.case, args.model, args.ct_to_mri, args.series)
    if not args.quiet:
        print(f"dbsplan: {result.reconstruction.status}")
        for entry, lead in zip(result.entries, result.reconstruction.leads):
            print(f"  {entry['name']}: {lead.note}")
        for c in result.comparisons:
            print(f"  {c.found} vs {c.planned}: {c.error_mm:.2f} mm (radial {c.radial_mm:.2f}, "
                  f"depth {c.depth_mm:+.2f}), {c.angle_deg:.1f} deg; nearest the target now: "
                  f"contact {c.nearest_contact}")
        for path in result.outputs:
            print(f"  {path}")
    return 0


def _plan(args) -> int:
    """`dbsplan plan CASE`: the planner window (dbsplan.planner; needs a display)."""
    load_case(args.case)  # a bad case: one line, exit 2, before any window
    return planner.launch(args.case, args.output)


def _register(args) -> int:
    options = {k: v for k, v in (("levels", args.levels), ("iterations", args.iterations),
                                 ("sampling", args.sampling), ("bins", args.bins)) if v is not None}
    run_register(args.mri, args.ct, args.output, picture=args.picture, frame=args.frame,
                 options=options, quiet=args.quiet)
    return 0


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

    solve = sub.add_parser("solve", help="solve the electric field of a case's active contacts",
                           description="Validate CASE, solve div(sigma grad V) = 0 around every "
                                       "lead with an active contact and write the potential, |E| "
                                       "and VTA volumes and report.md (impedance, VTA volume).")
    solve.add_argument("case", metavar="CASE.json")
    solve.add_argument("-o", "--output", metavar="OUTDIR", help="output folder (default out/<case name>)")
    solve.add_argument("-q", "--quiet", action="store_true", help="no progress output")
    solve.set_defaults(func=_solve)

    render = sub.add_parser("render", help="render the fused 3D scene of a case into fused.png",
                            description="Brain (masked MRI), skull (CT through ct_to_mri), fields "
                                        "around the active contacts and the leads in one volume "
                                        "rendering (vtkDBSMultiVolumeMapper), written to "
                                        "OUTDIR/fused.png.")
    render.add_argument("case", metavar="CASE.json")
    render.add_argument("-o", "--output", metavar="OUTDIR", help="output folder (default out/<case name>)")
    render.add_argument("--size", type=int, nargs=2, metavar=("W", "H"),
                        help="image size in pixels (default the case's snapshot size)")
    render.add_argument("-q", "--quiet", action="store_true", help="no progress output")
    render.set_defaults(func=_render)

    validate = sub.add_parser("validate", help="check a case file without running it",
                              description="Validate CASE and list the stages a run would build.")
    validate.add_argument("case", metavar="CASE.json")
    validate.set_defaults(func=_validate)

    mesh = sub.add_parser("mesh", help="mesh a case's brain and leads and write the quality report",
                          description="Run the stages the mesh needs (the brain: reference "
                                      "labels or phantom, else the MRI's skull strip; lead "
                                      "voxelization, CGAL meshing) and write mesh.mesh, "
                                      "mesh.vtu, mesh_quality.md, mesh_quality.json and "
                                      "mesh.png into OUTDIR.")
    mesh.add_argument("case", metavar="CASE.json")
    mesh.add_argument("-o", "--output", metavar="OUTDIR", help="output folder (default out/<case name>)")
    mesh.add_argument("-q", "--quiet", action="store_true", help="no progress output")
    mesh.set_defaults(func=_mesh)

    info = sub.add_parser("info", help="print the size and world geometry of images",
                          description="Print voxels, spacing, range and voxel-to-world matrix; "
                                      "for a folder, its DICOM series.")
    info.add_argument("images", metavar="IMAGE", nargs="+", help="image file or DICOM folder")
    info.set_defaults(func=_info)

    convert = sub.add_parser("convert", help="convert a DICOM series (or an image) to NIfTI or VTI",
                             description="Read a DICOM folder's series (or an image file) in "
                                         "world mm (RAS) and write it atomically "
                                         "(Documentation/ImageIO.md, DICOM).")
    convert.add_argument("input", metavar="DIR", help="DICOM folder (or .nii, .nii.gz, .nrrd, .vti)")
    convert.add_argument("--series", metavar="S", help="series number, UID or description "
                                                       "(needed when the folder holds several)")
    convert.add_argument("-o", "--output", metavar="OUT", required=True,
                         help="output image (.nii, .nii.gz or .vti)")
    convert.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    convert.set_defaults(func=_convert)

    strip = sub.add_parser("strip", help="skull-strip a T1 MRI into a brain mask",
                           description="Brain mask of a T1 MRI by morphology (vtkDBSSkullStrip, "
                                       "Documentation/SkullStrip.md); world geometry is kept. "
                                       "Exit code 2 when no brain is found (the message names "
                                       "the step and the thresholds).")
    strip.add_argument("image", metavar="IN", help="T1 MRI (.nii, .nii.gz, .nrrd, .nhdr, .vti)")
    strip.add_argument("-o", "--output", metavar="MASK", required=True,
                       help="brain mask, 0/1 unsigned char (.nii, .nii.gz or .vti)")
    strip.add_argument("--masked", metavar="OUT", help="also write the MRI with zeros outside the brain")
    strip.add_argument("--statistics", metavar=("VMEAN", "VSIGMA", "WMEAN", "WSIGMA"), nargs=4,
                       type=float, help="give the ventricle and white-matter mean and sigma "
                                        "instead of estimating them from the histogram")
    strip.add_argument("--steps", metavar="DIR", help="also write the binary image of each step "
                                                      "1-7 into DIR (stepN_NAME.nii.gz)")
    strip.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    strip.set_defaults(func=_strip)

    sweep = sub.add_parser("sweep", help="run a cohort / stimulation sweep on Dask",
                           description="Expand SWEEP.json (cases x grid or list of changes, "
                                       "Documentation/Sweeps.md), validate every run, and run "
                                       "what is not done yet in OUTDIR as Dask tasks: a local "
                                       "cluster of N worker processes, or an existing scheduler. "
                                       "Writes results.csv (and results.parquet when pandas has "
                                       "an engine) with one row per run. Exit 1 when a run failed "
                                       "(its row says why), 2 on a bad sweep file.")
    sweep.add_argument("sweep", metavar="SWEEP.json")
    sweep.add_argument("-o", "--output", metavar="OUTDIR", required=True, help="output folder")
    sweep.add_argument("--workers", type=int, metavar="N",
                       help="local worker processes (default 2; 0 runs in this process)")
    sweep.add_argument("--scheduler", metavar="tcp://HOST:8786", help="an existing Dask scheduler")
    sweep.add_argument("-q", "--quiet", action="store_true", help="no progress output")
    sweep.set_defaults(func=_sweep)


    recon = sub.add_parser("reconstruct", help="find the implanted leads in a post-operative CT",
                           description="Reconstruct every lead of POSTOP_CT (HU; vtkDBSLeadReconstruction, "
                                       "Documentation/Reconstruction.md) into LEADS.json in the case "
                                       "file's lead schema plus tip and trajectory; with --case also "
                                       "reconstruction.md and reconstruction.png comparing them with the plan.")
    recon.add_argument("ct", metavar="POSTOP_CT", help="post-operative CT in HU: a DICOM folder "
                                                       "or .nii, .nii.gz, .nrrd, .nhdr, .vti")
    recon.add_argument("--series", metavar="S", help="the CT's series number, UID or description "
                                                     "(needed when the DICOM folder holds several)")
    recon.add_argument("-o", "--output", metavar="LEADS.json", required=True)
    recon.add_argument("--case", metavar="CASE.json", help="the plan to compare with")
    recon.add_argument("--model", metavar="NAME", help="electrode model of every lead (default: best fit)")
    recon.add_argument("--ct-to-mri", metavar="MATRIX.json", help="CT->MRI matrix (a 4x4 JSON array, "
                                                                  "or a file with ct_to_mri, as a case)")
    recon.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    recon.set_defaults(func=_reconstruct)

    plan = sub.add_parser("plan", help="open the planning window on a case (needs a display)",
                          description="A window with the quad view and the trajectory views: place "
                                      "leads with the mouse or by numbers, set contacts, see the "
                                      "VTA follow live (Documentation/Planner.md); Save writes "
                                      "the case back, Run runs its outputs into OUTDIR.")
    plan.add_argument("case", metavar="CASE.json")
    plan.add_argument("-o", "--output", metavar="OUTDIR", help="output folder of Run (default out/<case name>)")
    plan.set_defaults(func=_plan)

    register = sub.add_parser("register", help="register a CT to a T1 MRI (rigid, mutual information)",
                              description="Rigid CT -> MRI registration by Mattes mutual information "
                              "(Documentation/Registration.md); writes {\"ct_to_mri\": 4x4, ...} "
                              "and a registration_check picture; --frame also fits the CT's "
                              "localiser rods to a frame geometry (ct_to_frame, FRE).")
    register.add_argument("mri", metavar="MRI", help="T1 MRI (fixed image)")
    register.add_argument("ct", metavar="CT", help="CT in HU (moving image)")
    register.add_argument("-o", "--output", metavar="JSON", required=True, help="result file (.json)")
    register.add_argument("--picture", metavar="PNG", help="registration check picture "
                          "(default: registration_check.png beside the result)")
    register.add_argument("--frame", metavar="GEOMETRY", help="frame geometry (a Resources/Frames "
                          "name such as phantom_posts, or a .json file)")
    register.add_argument("--levels", type=int, help="resolution levels (3)")
    register.add_argument("--iterations", type=int, help="iterations per level (at most; 500)")
    register.add_argument("--sampling", type=float, help="fraction of voxels sampled (0.1)")
    register.add_argument("--bins", type=int, help="histogram bins (32)")
    register.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    register.set_defaults(func=_register)

    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except DBSPlanError as error:
        print(f"dbsplan: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
