#!/usr/bin/env bash
# The training runs behind the README's results table (a benchmark, not a test: about 50 minutes on 2 cores).
#
#   bash benchmarks/train_results.sh [RUNS_DIR]     (default runs/)
#
# Trains one agent per env with the tuned defaults, evaluates it and the three
# baselines on the same 100 held-out seeds (robotraj evaluate --seed 0), and
# prints the markdown table the README carries. Every line below is also the
# command that reproduces one row on its own.
set -euo pipefail
RUNS=${1:-runs}
mkdir -p "$RUNS"
KIN='{"physics": false}'

train_and_evaluate() {  # env id, run name, timesteps, extra train args...
    local env=$1 name=$2 steps=$3
    shift 3
    robotraj train --env "$env" --timesteps "$steps" --seed 0 --no-physics --out "$RUNS/$name" --eval-every 10000 --eval-episodes 100 --no-progress "$@"
    robotraj evaluate --model "$RUNS/$name/model.zip" --episodes 100 --seed 0 --json "$RUNS/$name/eval-kinematic.json"
    robotraj evaluate --model "$RUNS/$name/model.zip" --episodes 100 --seed 0 --env-kwargs '{"physics": true}' --json "$RUNS/$name/eval-physics.json"
}

baselines() {  # env id, run name (the baselines' JSON goes beside that run's); cem and oracle search per episode
    for baseline in straight random heuristic cem oracle; do
        robotraj evaluate --baseline "$baseline" --env "$1" --episodes 100 --seed 0 --env-kwargs "$KIN" --json "$RUNS/$2/baseline-$baseline.json"
    done
}

train_and_evaluate RoboTraj/ViaPoint2R-v0 viapoint2r 60000 --algo sac
train_and_evaluate RoboTraj/ViaPoint2R-v0 viapoint2r-ppo 100000 --algo ppo
baselines RoboTraj/ViaPoint2R-v0 viapoint2r
train_and_evaluate RoboTraj/ViaPointArm-v0 viapointarm 6000 --algo sac --eval-every 2000
baselines RoboTraj/ViaPointArm-v0 viapointarm
train_and_evaluate RoboTraj/LSPBTuning-v0 lspbtuning 20000 --algo sac
baselines RoboTraj/LSPBTuning-v0 lspbtuning

# The reward-model bandit (issue L): 5 training seeds with the tuned defaults of hyperparams/bandit.yml,
# each evaluated on two disjoint sets of 100 test seeds (evaluate --seed 0 and --seed 1), paired with the
# heuristic on the same episodes, free and blocked apart (about 10 minutes per seed on 2 quiet cores).
for seed in 0 1 2 3 4; do
    robotraj train --env RoboTraj/ViaPoint2R-v0 --algo bandit --seed "$seed" --no-physics --env-kwargs '{"duration_action": true}' --out "$RUNS/viapoint2r-bandit-$seed" --no-progress --overwrite
done
python "$(dirname "$0")/paired_results.py" "$RUNS"/viapoint2r-bandit-{0,1,2,3,4} --sets 0 1 --json "$RUNS/viapoint2r-bandit-paired.json"

python "$(dirname "$0")/results_table.py" "$RUNS" --plot docs/images/viapoint2r-learning.png
