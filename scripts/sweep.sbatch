#!/bin/bash
# The full sensitivity sweeps of docs/sweep.md as a Slurm array job: one shard of the sweep's
# trial list per array task (the shards are disjoint and complete, and share the output
# directory). Submit with
#   sbatch --array=1-$SHARDS --export=ALL,GRASPCUE=$(command -v graspcue),OUT=/shared/sweep,SET=operator scripts/sweep.sbatch
# with SHARDS (default 4) the array's size, SET `operator` (the operator model's parameters and
# P7's gain) or `cue` (the cue laws' and the display's), then analyze the merged directory:
#   graspcue analyze /shared/sweep --out /shared/sweep-report
#SBATCH --job-name=graspcue-sweep
#SBATCH --cpus-per-task=1
#SBATCH --output=%x-%A_%a.out
set -euo pipefail
SHARDS="${SHARDS:-4}"
case "${SET:-operator}" in
    operator)
        SWEEP=(
            --sweep operator.reaction_delay_secs=0.1:0.25:2
            --sweep operator.hick_b_secs_per_bit=0.1:0.2:2
            --sweep operator.fitts_b_secs_per_bit=0.1:0.3:2
            --sweep operator.endpoint_noise_ratio=0.02:0.08:2
            --sweep operator.cue_compliance=0.1:0.9:2
            --sweep operator.force_detection_n=0.3:1.0:2
            --sweep operator.stall_secs=1.0:3.0:2
            --sweep operator.depth_error_ratio=0.0:0.3:2
            --sweep operator.depth_bias_ratio=-0.4:0.0:2
            --sweep policy.p7.kp_nm_per_rad=2.0:8.0:2
        ) ;;
    cue)
        SWEEP=(
            --sweep policy.hg1.update_period_secs=0.1:0.4:2
            --sweep policy.p7.blend_secs=0.1:0.6:2
            --sweep policy.guide.stiffness_n_per_m=75.0:300.0:2
            --sweep master.max_cue_force_n=10.0:20.0:2
        ) ;;
    *) echo "SET must be operator or cue" >&2; exit 2 ;;
esac
"${GRASPCUE:-graspcue}" study \
    --scenarios task1,task2,clutter --policies all --reps 10 --seed0 1 \
    "${SWEEP[@]}" \
    --jobs "${SLURM_CPUS_PER_TASK:-1}" \
    --shard "${SLURM_ARRAY_TASK_ID}/${SHARDS}" \
    --out "${OUT:?set OUT to the sweep directory}"
