# Issue 28's training measurement: ProFocus and w/o BD-MCTS with the offline roles on a stable 2,000-episode
# sample of R2R train (text world; the offline roles are tuned on train only, evals/README.md). Needs the data.
name: r2r-train-offline
description: the offline roles on R2R train, stable sample of 2,000 (seed 1)
env: mp3d
dataset: r2r
split: train
seed: 1
limits: {episodes: 2000}
shards: 1
concurrency: 4
runs:
  - {agent: profocus}
  - {agent: profocus-no-bdmcts}
