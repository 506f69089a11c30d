"""RFC without a window: import, train (blocking), bake, motion synthesis and crowds, preview, save.

    blender -b [scene.blend] --python rfc_blender/batch.py -- COMMAND [ARGS] [+ COMMAND [ARGS] ...]
    python rfc_blender/batch.py COMMAND [ARGS] [+ COMMAND [ARGS] ...]        (the bpy module)

Commands run in order on one Blender file, separated by a lone `+`; the armature an
`import` made and the job a `train` ran are what later commands use by default:

    open FILE.blend                      open a .blend (with the bpy module; blender takes it as an argument)
    import FILE [--asf ASF] [--fps F] [--no-mannequin]
                                         a .bvh, or an .amc with its .asf, onto a new armature
    train [--minutes M] [--mode implicit|explicit|off] [--explicit-bodies a,b] [--preset fast|paper]
          [--armature NAME] [--action NAME] [--frames START-END] [--from-file] [--job-dir DIR] [--resume]
          [--seed S] [--python PY] [--threads N] [--ray-address ADDR --ray-workers N]
                                         export the motion and train, waiting for the worker and
                                         printing a line per iteration; with --ray-*, the job's
                                         environments run as N Ray actors on that cluster
    bake [--job-dir DIR] [--target copy|self] [--no-arrows] [--newtons-per-metre N] [--python PY]
                                         the simulated motion as a new action, force arrows; prints metrics
    preview [--job-dir DIR] [--out DIR] [--frames N] [--size WxH]
                                         filmstrip.png of the baked result (Workbench) and learning_curve.png
    train-synth (--clips FILE_OR_GLOB... | --folder DIR | --actions A,B,...) [--asf ASF] [--armature NAME]
          [--minutes M] [--mode implicit|explicit|off] [--job-dir DIR] [--resume] [--seed S] [--python PY]
          [--threads N] [--ray-address ADDR --ray-workers N]
                                         train a motion synthesizer (dual policy: kinematic CVAE, then
                                         the RFC control policy tracking it) on clips of one skeleton,
                                         waiting for both stages and printing a line per iteration
    bake-synth [--job-dir DIR] [--seconds S] [--seed N] [--armature NAME] [--target copy|self]
          [--no-arrows] [--newtons-per-metre N] [--python PY]
                                         S seconds of new motion (seed N) as a new action on an armature
                                         of the clips' skeleton (default: the last imported), with arrows
    bake-crowd [--job-dir DIR] --count K [--seconds S] [--layout grid|scatter] [--spacing M]
          [--area WxH] [--facing random|DEG] [--seed N] [--armature NAME] [--workers N] [--arrows]
          [--ray-address ADDR] [--on-failure bake-others|bake-none]
                                         K characters from one rig (linked duplicates of its meshes), each
                                         its own seed and action, in the collection 'RFC Crowd <rig>';
                                         synthesis in parallel worker processes (--workers, default
                                         --threads), or as Ray tasks over a cluster (--ray-address);
                                         prints progress and the crowd's figures; characters that
                                         fail are named in one error line, the others baked (or,
                                         with bake-none, nothing added to the scene)
    report [--job-dir DIR]               the evaluated quality of the baked policy: success, MPJPE (world and
                                         root-relative), residual force, foot skating, ground penetration
    bake-synth / bake-crowd --bundled [NAME]
                                         the same with a synthesizer that ships with the add-on
                                         (models/NAME, default cmu_locomotion): no training; its rig
                                         (the clips' skeleton with the mannequin) is imported when the
                                         file has no armature of that skeleton. bake-crowd --filmstrip
                                         PNG renders the whole crowd at a few frames
    demo-crowd [--count 20] [--seconds 30] [--out DIR] [--threads N]
                                         a crowd from the bundled synthesizer, its filmstrip
                                         (DIR/crowd_filmstrip.png) and DIR/crowd.blend
    save OUT.blend                       save the file
    demo [--minutes M] [--out DIR] [--synthetic]
                                         the whole pipeline on the paper's ballet clip (CMU 05_06, shipped in
                                         examples/), or on a generated walk (--synthetic, or without examples/):
                                         import, train, bake, preview, save DIR/demo.blend, report

A crowd, headless:
    blender -b -P rfc_blender/batch.py -- import walk_001.bvh + train-synth --folder bandai/ --minutes 60 \\
        + bake-crowd --count 50 --seconds 60 --layout scatter --area 40x40 --spacing 2 + save crowd.blend

Background mode has no timers or modal operators, so `train` waits for the worker itself.
Exit status: 0 when every command worked; 1 with a message naming the problem otherwise;
2 for a bad command line.

Example:
    blender -b -P rfc_blender/batch.py -- import 05_06.amc --asf 08.asf + train --minutes 5 \\
        + bake + preview --out demo + save demo.blend
"""
import argparse
import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

TINY = {"env": {"num_envs": 2, "num_threads": 1},
        "ppo": {"samples_per_iter": 128, "minibatch_size": 64, "epochs": 1, "policy_hidden": [32], "value_hidden": [32]}}
"""--tiny (hidden, for tests): a few hundred samples per iteration with tiny networks."""
TINY_SYNTH = {"kinematic": {"cvae": {"enc_hidden": 32, "dec_hidden": 48, "mlp_hidden": 32, "z_dim": 8, "batch_size": 16},
                            "steps_per_iteration": 4, "data": {"stride": 3}},
              "control": {"env": {"num_envs": 2, "num_threads": 1}, "ppo": TINY["ppo"], "evaluation": {"seconds": 2}}}
"""train-synth --tiny (hidden, for tests): tiny CVAE and control networks and batches."""


class BatchError(Exception):
    """A command that cannot be carried out; its message is printed and the exit status is 1."""


def command_line(argv=None):
    """The batch arguments: after `--` under Blender, else everything after the script."""
    argv = sys.argv if argv is None else argv
    if "--" in argv:
        return argv[argv.index("--") + 1:]
    if argv and os.path.basename(argv[0]).startswith("batch"):
        return argv[1:]
    return []


def split_commands(args):
    out, cur = [], []
    for a in args:
        if a == "+":
            if cur:
                out.append(cur)
            cur = []
        else:
            cur.append(a)
    if cur:
        out.append(cur)
    return out


def parser():
    p = argparse.ArgumentParser(prog="batch.py", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog=__doc__.split("\n\n", 1)[1])
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("open", help="open a .blend")
    s.add_argument("file")
    s = sub.add_parser("import", help="import a .bvh or .amc onto a new armature")
    s.add_argument("file")
    s.add_argument("--asf", default="")
    s.add_argument("--fps", type=float, default=None, help="frame rate of an AMC (default 120)")
    s.add_argument("--no-mannequin", action="store_true", help="no collision-shape meshes on the bones")
    s.add_argument("--scale", type=float, default=1.0, help="the figure this many times larger (a file not to scale)")
    s.add_argument("--target-height", type=float, default=0.0, help="scale the figure to this height in metres")
    s = sub.add_parser("train", help="train RFC on an armature's motion (blocking)")
    s.add_argument("--minutes", type=float, default=10.0)
    s.add_argument("--mode", choices=("implicit", "explicit", "off"), default="implicit")
    s.add_argument("--explicit-bodies", default="")
    s.add_argument("--preset", choices=("fast", "paper"), default="fast")
    s.add_argument("--motion", choices=("auto", "general", "run"), default="auto",
                   help="the kind of motion: run caps the residual force's push and keeps the feet from sliding "
                        "(core/training.py MOTION_SETTINGS); auto picks run for a clip that runs (core/motion_kind.py)")
    s.add_argument("--armature", default="", help="armature object (default: the last imported, else the active)")
    s.add_argument("--action", default="", help="action to train on (default: the armature's)")
    s.add_argument("--frames", default="", help="START-END scene frames (default: the action's keys)")
    s.add_argument("--from-file", action="store_true",
                   help="train on the file the armature was imported from (whole, its own joint layout)")
    s.add_argument("--job-dir", default="", help="the job folder (default: a new one in the jobs folder)")
    s.add_argument("--resume", action="store_true", help="continue the job in --job-dir")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--python", default="", help="interpreter with mujoco and torch (default: auto-detected)")
    _threads_flag(s)
    _ray_training_flags(s)
    s.add_argument("--settings", default="", metavar="JSON",
                   help='job config settings on top of the defaults, e.g. \'{"env": {"residual_log_std": -1.0}}\' '
                        "(core/training.py)")
    s.add_argument("--iterations", type=int, default=0, help=argparse.SUPPRESS)
    s.add_argument("--tiny", action="store_true", help=argparse.SUPPRESS)
    s = sub.add_parser("bake", help="bake a trained job onto its armature")
    s.add_argument("--job-dir", default="")
    s.add_argument("--target", choices=("copy", "self"), default="copy")
    s.add_argument("--no-arrows", action="store_true")
    s.add_argument("--newtons-per-metre", type=float, default=200.0)
    s.add_argument("--python", default="")
    s = sub.add_parser("preview", help="filmstrip and learning-curve PNGs")
    s.add_argument("--job-dir", default="")
    s.add_argument("--out", default="", help="folder for the PNGs (default: the job folder)")
    s.add_argument("--frames", type=int, default=5)
    s.add_argument("--size", default="240x320")
    s = sub.add_parser("train-synth", help="train a motion synthesizer on clips of one skeleton (blocking)")
    s.add_argument("--clips", nargs="+", default=[], help="motion files or glob patterns (.bvh, .amc, .npz)")
    s.add_argument("--folder", default="", help="a folder of .bvh files (or .amc files with one .asf)")
    s.add_argument("--asf", default="", help="ASF skeleton of .amc clips")
    s.add_argument("--actions", default="", help="comma-separated actions of --armature to export and learn from")
    s.add_argument("--armature", default="", help="armature playing the actions (default: the last imported)")
    s.add_argument("--minutes", type=float, default=10.0, help="budget of both stages together")
    s.add_argument("--mode", choices=("implicit", "explicit", "off"), default="implicit")
    s.add_argument("--job-dir", default="", help="the job folder (default: a new one in the jobs folder)")
    s.add_argument("--resume", action="store_true", help="continue the job in --job-dir")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--python", default="")
    _threads_flag(s)
    _ray_training_flags(s)
    s.add_argument("--iterations", type=int, default=0, help=argparse.SUPPRESS)
    s.add_argument("--tiny", action="store_true", help=argparse.SUPPRESS)
    s = sub.add_parser("bake-synth", help="bake new motion of a motion synthesizer onto an armature")
    s.add_argument("--job-dir", default="", help="a train-synth job (or a core train-dual job folder)")
    _bundled_flag(s)
    s.add_argument("--seconds", type=float, default=10.0)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--armature", default="", help="armature of the clips' skeleton (default: the last imported)")
    s.add_argument("--target", choices=("copy", "self"), default="copy")
    s.add_argument("--no-arrows", action="store_true")
    s.add_argument("--newtons-per-metre", type=float, default=200.0)
    s.add_argument("--python", default="")
    s = sub.add_parser("bake-crowd", help="bake a crowd of synthesized characters from one rig")
    s.add_argument("--job-dir", default="", help="a train-synth job (or a core train-dual job folder)")
    _bundled_flag(s)
    s.add_argument("--filmstrip", default="", help="render a filmstrip PNG of the whole crowd here")
    s.add_argument("--count", type=int, required=True)
    s.add_argument("--seconds", type=float, default=10.0)
    s.add_argument("--layout", choices=("grid", "scatter"), default="grid")
    s.add_argument("--spacing", type=float, default=2.0, help="metres between characters (minimum, for scatter)")
    s.add_argument("--area", default="10x10", help="WxH metres of the scatter area")
    s.add_argument("--facing", default="random", help="'random' or a direction in degrees about Z (0 = the rig's)")
    s.add_argument("--seed", type=int, default=0, help="crowd seed: character k synthesizes with seed*1000+k")
    s.add_argument("--armature", default="", help="the rig (default: the last imported)")
    s.add_argument("--workers", type=int, default=0, help="synthesis processes at once (default --threads)")
    s.add_argument("--threads", type=int, default=1)
    s.add_argument("--arrows", action="store_true", help="residual-force arrows per character")
    s.add_argument("--on-failure", choices=("bake-others", "bake-none"), default="bake-others",
                   help="when characters fail: bake the others, or add nothing to the scene")
    s.add_argument("--ray-address", default="", help="synthesize the characters as Ray tasks on this cluster "
                                                     "(auto, HOST:6379, ray://HOST:10001)")
    s.add_argument("--python", default="")
    s = sub.add_parser("report", help="print the quality of the job's evaluated policy (metrics.json)")
    s.add_argument("--job-dir", default="")
    s = sub.add_parser("demo-crowd", help="a crowd from the bundled synthesizer: bake, filmstrip, save")
    s.add_argument("--count", type=int, default=20)
    s.add_argument("--seconds", type=float, default=30.0)
    s.add_argument("--out", default="demo_out")
    s.add_argument("--threads", type=int, default=2)
    s.add_argument("--python", default="")
    s = sub.add_parser("save", help="save the .blend")
    s.add_argument("file")
    s = sub.add_parser("demo", help="import -> train -> bake -> preview -> save on a demo clip")
    s.add_argument("--minutes", type=float, default=3.0)
    s.add_argument("--out", default="demo_out")
    s.add_argument("--synthetic", action="store_true", help="use the generated walk instead of examples/05_06.amc")
    s.add_argument("--python", default="")
    s.add_argument("--iterations", type=int, default=0, help=argparse.SUPPRESS)
    s.add_argument("--tiny", action="store_true", help=argparse.SUPPRESS)
    _check_numbers(p)
    return p


def _arg_limits():
    """{flag's dest: core.config_limits.Range}; other number flags get config_limits.DEFAULT."""
    from core.config_limits import AT_LEAST_1, SEED, THREADS, Range

    positive = Range(0.0, 1e7, lo_open=True)
    return {"minutes": positive, "seconds": positive, "fps": Range(0.0, 10000.0, lo_open=True), "seed": SEED,
            "threads": THREADS, "workers": Range(0, 1024), "ray_workers": Range(0, 4096), "iterations": Range(0, 1e9),
            "newtons_per_metre": positive, "frames": Range(1, 1000), "count": Range(1, 100000),
            "spacing": Range(0.0, 1e4, lo_open=True), "scale": Range(0.001, 1000.0), "target_height": Range(0.0, 100.0)}


def _check_numbers(p):
    """Every int/float flag of every command is range-checked (core.config_limits), so NaN,
    inf, a negative count or a word is a bad command line naming the flag and what is allowed."""
    _use_source_tree()
    from core.config_limits import DEFAULT

    limits = _arg_limits()
    for sub in p._subparsers._group_actions[0].choices.values():
        for action in sub._actions:
            if action.type in (int, float):
                action.type = _bounded(action.type, limits.get(action.dest, DEFAULT))


def _bounded(kind, rng):
    """An argparse type: `kind` (int or float) within `rng`."""
    def parse(text):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {rng.describe(kind is int)}, got {text!r}") from None
        if not rng.allows(value):
            raise argparse.ArgumentTypeError(f"{text} is out of range; allowed: {rng.describe(kind is int)}")
        return value
    parse.__name__ = kind.__name__
    return parse


def _bundled_flag(s):
    s.add_argument("--bundled", nargs="?", const="cmu_locomotion", default="", metavar="NAME",
                   help="use a synthesizer that ships with the add-on (models/NAME, default cmu_locomotion) "
                        "instead of --job-dir; its rig is imported when no armature of its skeleton is there")


def demo_crowd_commands(args):
    """The command lines `demo-crowd` runs: the bundled synthesizer's crowd, its filmstrip, the .blend."""
    out = os.path.abspath(args.out)
    crowd = ["bake-crowd", "--bundled", "--count", str(args.count), "--seconds", str(args.seconds), "--layout",
             "grid", "--spacing", "2.5", "--seed", "1", "--threads", str(args.threads),
             "--filmstrip", os.path.join(out, "crowd_filmstrip.png")] + (["--python", args.python] if args.python else [])
    return [crowd, ["save", os.path.join(out, "crowd.blend")]]


def demo_commands(args):
    """The command lines the `demo` command runs."""
    from core.commands.demo import DEMO_SETTINGS, demo_budget, demo_clip

    out = os.path.abspath(args.out)
    os.makedirs(out, exist_ok=True)
    clip, asf, what = demo_clip(out, args.synthetic)
    print(f"[rfc] demo: {what}", flush=True)
    job = os.path.join(out, "job")
    if os.path.isdir(job) and os.listdir(job):
        import shutil

        shutil.rmtree(job)
    train = ["train", "--minutes", str(args.minutes), "--job-dir", job, "--from-file"]
    if asf:  # the ballet clip, not the generated walk: its settings, and overtime while it has not played whole
        overtime = {} if args.iterations else {"budget": demo_budget(args.minutes)}
        train += ["--settings", json.dumps({**DEMO_SETTINGS, **overtime})]
    train += ["--iterations", str(args.iterations)] if args.iterations else []
    train += ["--tiny"] if args.tiny else []
    train += ["--python", args.python] if args.python else []
    imp = ["import", clip] + (["--asf", asf] if asf else [])
    return [imp, train, ["bake"], ["preview", "--out", out], ["save", os.path.join(out, "demo.blend")], ["report"]]


def _train_overrides(args):
    """The job config settings of `train --settings JSON` (and --tiny's), merged one level deep."""
    settings = {}
    if args.settings:
        try:
            settings = json.loads(args.settings)
        except json.JSONDecodeError as err:
            raise BatchError(f"--settings: not valid JSON ({err.msg} at character {err.pos})") from None
        if not isinstance(settings, dict):
            raise BatchError("--settings: expected a JSON object of job config settings")
    if args.tiny:
        from rfc_blender.jobs import merged_settings

        settings = merged_settings(TINY, settings)
    return settings or None


class Session:
    """What the commands of one call share: the armature, the job, the baked copy."""

    def __init__(self):
        self.armature = None
        self.job = None
        self.baked = None
        self.pictures = []


def _python(args):
    from rfc_blender import prefs

    if getattr(args, "python", ""):
        prefs.FALLBACK.python_path = args.python
    python, how = prefs.interpreter()
    if python is None:
        raise BatchError(how)
    return python


def _job_dir(session, args):
    path = args.job_dir or (session.job.job_dir if session.job else "")
    if not path:
        raise BatchError("no job: run `train` first in this call or give --job-dir")
    if not os.path.isdir(path):
        raise BatchError(f"{path}: no such job folder")
    return os.path.abspath(path)


def run_command(session, args):
    import bpy

    from rfc_blender import bake, jobs, prefs, preview, training

    context = bpy.context
    if args.command == "open":
        bpy.ops.wm.open_mainfile(filepath=os.path.abspath(args.file))
        session.armature = None
    elif args.command == "import":
        path = os.path.abspath(args.file)
        kwargs = {"filepath": path, "mannequin": not args.no_mannequin, "scale": args.scale,
                  "target_height": args.target_height}
        try:
            if path.lower().endswith(".amc"):
                kwargs["asf"] = os.path.abspath(args.asf) if args.asf else ""
                if args.fps:
                    kwargs["fps"] = args.fps
                bpy.ops.rfc.import_amc(**kwargs)
            else:
                bpy.ops.rfc.import_bvh(**kwargs)
        except RuntimeError as err:  # the operator's ERROR report
            raise BatchError(str(err).replace("Error: ", "", 1).strip()) from None
        session.armature = context.object
        print(f"[rfc] imported {os.path.basename(path)} as '{session.armature.name}' "
              f"({len(session.armature.data.bones)} bones)", flush=True)
    elif args.command == "train":
        python = _training_settings(prefs, args)
        if args.resume:
            info = _resume(session, args, context, python)
        else:
            obj = bpy.data.objects.get(args.armature) if args.armature else session.armature or context.object
            if obj is None or obj.type != "ARMATURE":
                raise BatchError(f"no armature {args.armature!r}" if args.armature else "no armature: import one first")
            action = None
            if args.action:
                action = bpy.data.actions.get(args.action)
                if action is None:
                    raise BatchError(f"no action {args.action!r}")
            start = end = None
            if args.frames:
                try:
                    start, end = (int(v) for v in args.frames.split("-"))
                except ValueError:
                    raise BatchError(f"--frames {args.frames!r}: expected START-END") from None
            try:
                info = training.start(context, obj, action=action, frame_start=start, frame_end=end, mode=args.mode,
                                      explicit_bodies=[b for b in args.explicit_bodies.split(",") if b],
                                      preset=args.preset, minutes=args.minutes, iterations=args.iterations or None,
                                      seed=args.seed, overrides=_train_overrides(args), python=python,
                                      job_dir=args.job_dir or None, from_file=args.from_file, motion=args.motion)
            except (ValueError, RuntimeError, OSError) as err:
                raise BatchError(str(err)) from None
            session.armature = obj
        session.job = info
        _wait_for(info, "", jobs.progress_line)
    elif args.command == "bake":
        job_dir = _job_dir(session, args)
        python = _python(args) if jobs.result_is_stale(job_dir) else None
        meta = jobs._read_json(os.path.join(job_dir, jobs.META)) or {}
        obj = bpy.data.objects.get(meta.get("armature", "")) or session.armature
        try:
            dest, action, coll = bake.bake_job(context, job_dir, obj=obj, target=args.target.upper(),
                                               arrows=not args.no_arrows, newtons_per_metre=args.newtons_per_metre,
                                               python=python)
        except (RuntimeError, ValueError, OSError) as err:
            raise BatchError(str(err)) from None
        session.baked, session.armature = dest, obj
        print(f"[rfc] baked {os.path.basename(job_dir)} onto '{dest.name}' as '{action.name}'"
              f"{', arrows in ' + repr(coll.name) if coll else ''}", flush=True)
        print(f"[rfc] metrics {bake.job_metrics(job_dir)}", flush=True)
    elif args.command == "preview":
        job_dir = _job_dir(session, args)
        out = os.path.abspath(args.out or job_dir)
        os.makedirs(out, exist_ok=True)
        try:
            w, h = (int(v) for v in args.size.lower().split("x"))
        except ValueError:
            raise BatchError(f"--size {args.size!r}: expected WxH") from None
        curve = preview.curve_png(job_dir, os.path.join(out, "learning_curve.png"))
        print(f"[rfc] wrote {curve}", flush=True)
        if not os.path.exists(os.path.join(job_dir, "result.npz")):
            raise BatchError("no result to preview: run `bake` first")
        reference = session.armature if session.baked is not None and session.baked != session.armature else None
        strip = preview.filmstrip(context, job_dir, os.path.join(out, "filmstrip.png"), count=args.frames,
                                  size=(w, h), reference=reference)
        print(f"[rfc] wrote {strip}", flush=True)
        session.pictures = [strip, curve]
    elif args.command in ("train-synth", "bake-synth", "bake-crowd"):
        _synth_command(session, args)
    elif args.command == "report":
        from rfc_blender import quality

        job_dir = _job_dir(session, args)
        metrics = bake.job_metrics(job_dir)
        if metrics is None:
            raise BatchError("no metrics.json: run `bake` first")
        for line in quality.report(metrics):
            print(f"[rfc] {line}", flush=True)
        for path in session.pictures:
            print(f"[rfc] see {path}", flush=True)
    elif args.command == "save":
        path = os.path.abspath(args.file)
        os.makedirs(os.path.dirname(path), exist_ok=True)
        bpy.ops.wm.save_as_mainfile(filepath=path, check_existing=False)
        print(f"[rfc] saved {path}", flush=True)


def _armature(session, args, meta=None):
    import bpy

    if args.armature:
        obj = bpy.data.objects.get(args.armature)
        if obj is None or obj.type != "ARMATURE":
            raise BatchError(f"no armature {args.armature!r}")
        return obj
    obj = session.armature or bpy.data.objects.get((meta or {}).get("armature", "")) or bpy.context.object
    if obj is None or obj.type != "ARMATURE":
        raise BatchError("no armature: import one of the clips' files first or give --armature")
    return obj


def _wait_for(info, what, progress_line):
    """Block until a training job ends, printing its progress; Ctrl-C cancels it. Raises
    BatchError unless it is done."""
    from rfc_blender import jobs

    print(f"[rfc] training {what}{info.name} in {info.job_dir} (pid {info.pid})", flush=True)
    try:
        jobs.wait(info, on_progress=lambda i, r: print(progress_line(i, r), flush=True),
                  on_eval=lambda i, r: print(jobs.eval_line(i, r), flush=True))
    except KeyboardInterrupt:
        jobs.cancel(info)
        jobs.wait(info)
    print(f"[rfc] {info.name}: {info.summary_line()}", flush=True)
    if info.state != jobs.DONE:
        raise BatchError(f"training {info.state}: {info.message or 'see ' + os.path.join(info.job_dir, jobs.LOG)}")


def _resume(session, args, context, python):
    """Resume the job of --job-dir (an RFC or a motion-synthesizer job)."""
    from rfc_blender import jobs, training

    info = jobs.open_job(_job_dir(session, args))
    if not info.can_resume:
        raise BatchError(f"{info.job_dir}: nothing to resume ({info.state})")
    training.JOBS[info.job_dir] = info
    training.resume(context, info, python=python)
    return info


def _synth_command(session, args):
    """train-synth, bake-synth and bake-crowd."""
    import bpy

    from rfc_blender import jobs, prefs, synth_jobs, synthesis, training

    context = bpy.context
    if args.command == "train-synth":
        python = _training_settings(prefs, args)
        if args.resume:
            info = _resume(session, args, context, python)
        else:
            clips, asf, actions, obj = list(args.clips), args.asf, [], None
            try:
                if args.folder:
                    found, found_asf = synthesis.folder_clips(args.folder)
                    clips += found
                    asf = asf or found_asf
                if args.actions:
                    obj = _armature(session, args)
                    for name in (a.strip() for a in args.actions.split(",") if a.strip()):
                        action = bpy.data.actions.get(name)
                        if action is None:
                            raise BatchError(f"no action {name!r}")
                        actions.append(action)
                if not clips and not actions:
                    raise BatchError("give --clips, --folder or --actions to learn from")
                info = synthesis.start_training(context, obj=obj, actions=actions, clips=clips, asf=asf,
                                                minutes=args.minutes, iterations=args.iterations or None,
                                                seed=args.seed, mode=args.mode,
                                                overrides=TINY_SYNTH if args.tiny else None, python=python,
                                                job_dir=args.job_dir or None)
            except (ValueError, RuntimeError, OSError) as err:
                raise BatchError(str(err)) from None
        session.job = info
        _wait_for(info, "motion synthesizer ", synth_jobs.progress_line)
        return
    if args.bundled:
        from rfc_blender import bundled

        job_dir = bundled.synthesizers().get(args.bundled)
        if job_dir is None:
            raise BatchError(f"no bundled synthesizer {args.bundled!r}; the add-on ships: "
                             f"{', '.join(bundled.synthesizers()) or 'none'}")
        # the rig: the named or last imported armature if it has the skeleton, else found or imported
        obj = _armature(session, args) if args.armature or session.armature else None
    else:
        job_dir = _job_dir(session, args)
        meta = jobs._read_json(os.path.join(job_dir, jobs.META)) or {}
        obj = _armature(session, args, meta)
    python = _python(args)
    if args.command == "bake-synth":
        try:
            dest, action, coll, fig = synthesis.bake_synthesis(
                context, job_dir, obj, seconds=args.seconds, seed=args.seed, target=args.target.upper(),
                arrows=not args.no_arrows, newtons_per_metre=args.newtons_per_metre, python=python)
        except (RuntimeError, ValueError, OSError) as err:
            raise BatchError(str(err)) from None
        session.baked = dest
        print(f"[rfc] synthesized {args.seconds:g} s (seed {args.seed}) in {fig.get('wall_s')} s "
              f"({fig.get('realtime_factor')}x real time, {fig.get('falls')} falls) -> {fig['out']}", flush=True)
        print(f"[rfc] baked onto '{dest.name}' as '{action.name}'{', arrows in ' + repr(coll.name) if coll else ''}",
              flush=True)
        return
    try:
        w, h = (float(v) for v in args.area.lower().split("x"))
    except ValueError:
        raise BatchError(f"--area {args.area!r}: expected WxH") from None
    facing = args.facing if args.facing.lower() == "random" else args.facing
    if facing != "random":
        try:
            float(facing)
        except ValueError:
            raise BatchError(f"--facing {args.facing!r}: 'random' or degrees") from None
    prefs.FALLBACK.threads = max(1, args.threads)
    try:
        crowd = synthesis.CrowdBake(context, job_dir, obj, args.count, args.seconds, layout=args.layout,
                                    spacing=args.spacing, area=(w, h), facing=facing, seed=args.seed,
                                    workers=args.workers or args.threads, python=python, arrows=args.arrows,
                                    ray_address=args.ray_address, on_failure=args.on_failure)
        where = f"Ray tasks on {crowd.ray_address}" if crowd.ray_address else f"{crowd.workers} synthesis worker(s)"
        print(f"[rfc] crowd of {args.count} x {args.seconds:g} s from '{crowd.rig.name}', {where}", flush=True)
        crowd.run(on_progress=lambda c: print(f"[rfc] {c.status_text()}  {100 * c.fraction:3.0f}%", flush=True))
    except (RuntimeError, ValueError, OSError) as err:
        raise BatchError(str(err)) from None
    summary = crowd.summary()
    print(f"[rfc] crowd {json.dumps(summary)}", flush=True)
    if crowd.failed:
        raise BatchError(crowd.failure_line())
    if args.filmstrip:
        from rfc_blender import preview

        os.makedirs(os.path.dirname(os.path.abspath(args.filmstrip)), exist_ok=True)
        path = preview.crowd_filmstrip(context, crowd.collection, os.path.abspath(args.filmstrip))
        print(f"[rfc] wrote {path}", flush=True)


def _threads_flag(s):
    s.add_argument("--threads", type=int, default=None,
                   help="CPU cores the job trains on (default: this machine's, up to 8)")


def _ray_training_flags(s):
    s.add_argument("--ray-address", default="", help="Ray cluster for the job's environments (README, Ray)")
    s.add_argument("--ray-workers", type=int, default=0, help="Ray actors the environments are split over")


def _training_settings(prefs, args):
    """The training interpreter of `train`/`train-synth`; their threads and Ray flags become the
    preferences new jobs are made with (Ray when both --ray-address and --ray-workers are given)."""
    if bool(args.ray_address) != (args.ray_workers > 0):
        raise BatchError("give both --ray-address and --ray-workers N (or neither)")
    prefs.FALLBACK.threads = args.threads or prefs.DEFAULT_THREADS
    prefs.FALLBACK.ray_address, prefs.FALLBACK.ray_workers = args.ray_address, max(0, args.ray_workers)
    return _python(args)


def _use_source_tree():
    if sys.path and os.path.abspath(sys.path[0] or ".") == HERE:
        sys.path.pop(0)  # run as a script: its own folder must not shadow packages with its module names
    if ROOT not in sys.path:
        sys.path.insert(0, ROOT)


def setup():
    """Import the add-on from this source tree and register it unless an installed copy already is."""
    _use_source_tree()
    import bpy
    import rfc_blender

    if not hasattr(bpy.types, "RFC_OT_train"):
        rfc_blender.register()
    return rfc_blender


def main(argv=None):
    args = command_line(argv)
    p = parser()
    if not args or args[0] in ("-h", "--help", "help"):
        p.print_help()
        return 0 if args else 2
    commands = []
    for words in split_commands(args):
        try:
            commands.append(p.parse_args(words))
        except SystemExit as e:  # argparse printed the problem
            return int(e.code or 0) or 2
    setup()
    expanded = []
    for cmd in commands:
        if cmd.command == "demo":
            expanded += [p.parse_args(words) for words in demo_commands(cmd)]
        elif cmd.command == "demo-crowd":
            expanded += [p.parse_args(words) for words in demo_crowd_commands(cmd)]
        else:
            expanded.append(cmd)
    session = Session()
    for cmd in expanded:
        try:
            run_command(session, cmd)
        except BatchError as err:
            print(f"[rfc] error in `{cmd.command}`: {err}", file=sys.stderr, flush=True)
            return 1
    return 0


if __name__ == "__main__":
    status = main()
    if "rfc_blender" in sys.modules:  # bpy is loaded: 4.2/4.5 bpy modules crash or hang at a normal exit
        from rfc_blender import anim_compat

        anim_compat.exit_process(status)
    sys.exit(status)
