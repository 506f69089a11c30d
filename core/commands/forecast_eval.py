"""`python -m core forecast-eval DIR [DIR...] [--clips ...] [--samples 10] [--json]`: Table 1 on our data."""
import json
import os


def add_parser(subparsers):
    p = subparsers.add_parser("forecast-eval", help="MAE / FAE of trained forecasters on held-out clips (Table 1)",
                              description="Forecast 2 s from 1 s of held-out motion with each trained kinematic model "
                                          "(train-kinematic job directories) and the zero-velocity baseline; "
                                          "prints MAE and FAE in joint-angle space.")
    p.add_argument("dirs", nargs="+", metavar="DIR",
                   help="train-kinematic job directories, and train-dual ones (the dual policy, its ablations)")
    p.add_argument("--clips", nargs="+", help="evaluation clips (files/globs); clips any model trained on are "
                                              "dropped. Default: the first model's held-out clips")
    p.add_argument("--asf", help="ASF skeleton of .amc clips")
    p.add_argument("--samples", type=int, default=10, help="forecast samples of stochastic methods (default 10)")
    p.add_argument("--stride", type=int, default=10, help="frames between evaluation windows (default 10)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the table")


def run(args):
    import torch

    from ..cli import CommandError
    from ..kinematic.dataset import expand_clips, load_clips
    from ..kinematic.evaluate import compare, format_table
    from ..kinematic.model_data import model_clips, model_humanoid
    from ..kinematic.models import load_forecaster

    from ..jobs import policy_file
    from ..jobs.files import read_json
    from ..synthesis.forecast import dual_label, physics_forecaster
    from ..synthesis.job import load_dual_job

    torch.set_num_threads(1)
    dual_dirs = [d for d in args.dirs if "kinematic" in (read_json(os.path.join(d, "config.json"), {}) or {})]
    kin_dirs = [d for d in args.dirs if d not in dual_dirs]
    for d in dual_dirs:  # a dual job brings its own kinematic policy into the table
        k = load_dual_job(d).kinematic_dir
        if all(os.path.abspath(k) != os.path.abspath(x) for x in kin_dirs):
            kin_dirs.append(k)
    if not kin_dirs:
        raise CommandError("give at least one train-kinematic or train-dual job directory")
    models = [(d, load_forecaster(d)) for d in kin_dirs]
    physics = []
    for d in dual_dirs:
        forecast, job = physics_forecaster(d)
        # the meta (best.json or policy.json) of the policy physics_forecaster plays
        meta = read_json(policy_file(d)[0].with_suffix(".json"), {}) or {}
        physics.append((dual_label(job), forecast, {"job_dir": os.path.abspath(d),
                                                   "budget": f"{meta.get('iteration', '?')} it, {meta.get('samples', '?')} samples"}))
    first = models[0][1].meta
    for d, fc in models[1:]:
        m = fc.meta
        if (m["dim"], fc.past, fc.future) != (first["dim"], models[0][1].past, models[0][1].future):
            raise CommandError(f"{d}: its features or horizon differ from {models[0][0]}'s; compare models of one setup")
    trained = set().union(*(set(fc.meta["train_clips"]) for _, fc in models))
    if args.clips:
        paths = expand_clips(args.clips)
        dropped = [p for p in paths if os.path.basename(p) in trained]
        paths = [p for p in paths if os.path.basename(p) not in trained]
        if not paths:
            raise CommandError("no held-out clip to evaluate on (every given clip was used in training)")
        trained_on = models[0][1].meta["job"]["data"]
        # held-out clips prepared as the models' training clips were (older models: unrepaired)
        align = trained_on.get("align_hinges", False)
        data = load_clips(paths, args.asf, trained_on["fps"], signature=first["signature"],
                          repair=trained_on.get("repair", False), align=align,
                          humanoid=model_humanoid(models[0][1]) if align else None)
    else:  # the first model's held-out clips (a shipped model: from its packed clips.npz)
        dropped, data = [], model_clips(models[0][1], held_out=True)
    rows, info = compare(models, data, args.samples, args.stride, args.seed, dropped, physics)
    if args.json:
        print(json.dumps({"rows": rows, "info": info}, sort_keys=True))
    else:
        print(format_table(rows, info))
    return 0
