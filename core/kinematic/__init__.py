"""Kinematic motion forecasting (the kinematic half of the paper's dual-policy control, Sec. 5).

    poses.py     qpos <-> per-frame pose features in the humanoid's heading frame
    dataset.py   clips of one skeleton -> features, clip-disjoint split, (p + f)-frame windows
    model_data.py  the clips a trained model learned from (its packed clips.npz, or its files)
    cvae.py      the CVAE kinematic policy kappa(x[t:t+f] | x[t-p:t], z) (ELBO, Eq. 6)
    erd.py       ERD-style deterministic recurrent forecaster (baseline)
    aclstm.py    auto-conditioned LSTM (baseline)
    models.py    the model registry and the forecaster loaded from a job directory
    train.py     the training job (progress, checkpoints, resume, SIGTERM)
    evaluate.py  MAE / FAE over the 2 s horizon (Table 1 of the paper)

Everything here is numpy + torch; no mujoco simulation beyond building the humanoid.
"""
