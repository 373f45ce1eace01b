# Lower body recipe L4 (docs/lower_recipes.md): recipe L3's residual over the stiff stance, resumed
# from its iteration 2,000 (models/lower_body_residual) with the paper's randomisation table
# ("Domain Randomization Settings", DomainRandomization's defaults) grown by a curriculum from
# the nominal model. L2 grew the ranges while the amplitude curriculum shrank the motion and ended
# below its start; here the motion is at full amplitude from the start (L3 already stands it) and
# only the ranges move: level 0 is the nominal model L3 was trained on, +0.1 each time 128 ended
# episodes fall under 20 %, -0.1 above 50 %.
#
# Use: copy model_2000.pt, config.yaml, train_log.csv and command.txt of models/lower_body_residual
# into the run folder, then
#   top train lower --out <run> --resume --config configs/lower_residual_randomized.yaml --iterations 2800
# (--resume reads the run's saved L3 config and overlays this file on it.)
env:
  randomization:
    enabled: true
  randomization_curriculum:
    enabled: true
    initial: 0.0
    step: 0.1
    window: 128
    raise_below: 0.2
    lower_above: 0.5
