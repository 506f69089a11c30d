"""`python -m core pack-clips MODEL_DIR [--source DIR] [--out FILE]`: a trained synthesizer's
clips packed into one clips.npz (core.mocap.clipset), so it ships without the mocap files."""
import dataclasses
import os


def add_parser(subparsers):
    p = subparsers.add_parser("pack-clips", help="pack the clips a synthesizer learned from into its clips.npz",
                              description="Read the clips a trained kinematic model learned from, prepare them as "
                                          "it saw them (resampled, repaired, hinges aligned: its job's settings) "
                                          "and write their qpos and the skeleton/humanoid source clip to one "
                                          ".npz. Synthesis, gait --model, forecast-eval and the rig import read "
                                          "that file instead of the clips when it lies beside the kinematic job.")
    p.add_argument("model", metavar="MODEL_DIR",
                   help="a synthesizer folder (with kinematic/), a train-dual or a train-kinematic job directory")
    p.add_argument("--source", metavar="DIR",
                   help="take the model's clips by file name from this folder (default: the paths of its job's "
                        "config, relative to the job)")
    p.add_argument("--out", help="output file (default: clips.npz beside the kinematic job, where it is read)")


def run(args):
    from ..kinematic.dataset import load_clips
    from ..kinematic.model_data import CLIPSET_FILE, source_paths
    from ..mocap.clipset import ClipSet, save_clipset
    from .gait import model_forecaster

    fc = model_forecaster(args.model)
    d = fc.meta["job"]["data"]
    paths = source_paths(fc, args.source)
    repair, align, fps = bool(d.get("repair", False)), bool(d.get("align_hinges", False)), float(d.get("fps", 30.0))
    asf = d.get("asf") and os.path.join(str(fc.job_dir), d["asf"])
    data = load_clips(paths, asf, fps, signature=fc.meta.get("signature"), repair=repair, align=align)
    out = args.out or os.path.join(os.path.dirname(str(fc.job_dir)), CLIPSET_FILE)
    note = (f"{len(paths)} clips from {os.path.basename(os.path.dirname(paths[0]))}/ at {fps:g} Hz (repair {repair}, align {align}); "
            f"written by `python -m core pack-clips` for {os.path.basename(os.path.dirname(str(fc.job_dir)))}")
    source = dataclasses.replace(data.source, source=os.path.basename(data.source.source))  # no machine's paths
    save_clipset(ClipSet(data.names, data.qpos, fps, repair, align, source, note), out)
    print(f"wrote {out}: {len(data.names)} clips, {sum(q.shape[0] for q in data.qpos)} frames, "
          f"{os.path.getsize(out) / 1e6:.2f} MB")
    return 0
