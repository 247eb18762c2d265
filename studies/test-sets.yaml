# The ledger of test sets (docs/results.md, "How a claim is judged": a test set is spent once).
# A set is a task's training seeds evaluated on the test initial states (config.yaml's
# episode_seeds.<initial_states>; each task draws its own states from those seeds). `test` is
# the one study that is the set's test; `reused_by` the studies that trained or evaluated on it
# after it was spent: they are development, their scripts say so, and results/README.md marks
# them. tests/test_results.py checks the ledger against every record under results/ (each use
# of test initial states by a trained model is in it) and checks that the final set is unused.
sets:
  - name: pendulum-100-109
    task: pendulum
    training_seeds: [100, 101, 102, 103, 104, 105, 106, 107, 108, 109]
    initial_states: test
    test: pendulum/test
    reused_by:
      pendulum/timing: "seeds 100-104 again, after pendulum/test had reported on them"
  - name: dmc-cartpole-swingup-100-104
    task: dmc-cartpole-swingup
    training_seeds: [100, 101, 102, 103, 104]
    initial_states: test
    test: dmc-cartpole-swingup/test
    reused_by:
      dmc-cartpole-swingup/coverage: >-
        its test/ and equal-time/ parts: the balanced draw, designed after the per-episode
        draw's result on this set was known, then made the env config's default
      dmc-cartpole-swingup/timing: "the same seeds and states, after the test had reported"
  - name: pde-wave-100-104
    task: pde-wave
    training_seeds: [100, 101, 102, 103, 104]
    initial_states: test
    test: pde-wave/coverage
    reused_by: {}
  - name: metaworld-faucet-open-100-102
    task: metaworld-faucet-open
    training_seeds: [100, 101, 102]
    initial_states: test
    test: metaworld-faucet-open/sweep
    reused_by:
      metaworld-faucet-open/snapshots: >-
        the test's runs swept again at their checkpoint before the last, a secondary analysis
        its design stated before the sweep ran
  - name: metaworld-box-close-100-102
    task: metaworld-box-close
    training_seeds: [100, 101, 102]
    initial_states: test
    test: metaworld-box-close/sweep
    reused_by:
      metaworld-box-close/snapshots: >-
        the test's runs swept again at their checkpoint before the last, a secondary analysis
        its design stated before the sweep ran
  # The final set (issue 43): training seeds from 200 on (config.yaml's final_seeds) and initial
  # states no record had used (episode_seeds.final), one entry per task: each task draws its own
  # states from those seeds, and its one test is that task's final study, designed before it runs
  # (studies/<task>/final/design.yaml). `test: null`: not run yet, and no record may use it.
  - name: pendulum-final-200-219
    task: pendulum
    training_seeds: [200, 201, 202, 203, 204, 205, 206, 207, 208, 209, 210, 211, 212, 213, 214, 215, 216, 217, 218, 219]
    initial_states: final
    test: pendulum/final
    reused_by: {}
  - name: dmc-cartpole-swingup-final-200-219
    task: dmc-cartpole-swingup
    training_seeds: [200, 201, 202, 203, 204, 205, 206, 207, 208, 209, 210, 211, 212, 213, 214, 215, 216, 217, 218, 219]
    initial_states: final
    test: dmc-cartpole-swingup/final
    reused_by: {}
  - name: metaworld-faucet-open-final-200-209
    task: metaworld-faucet-open
    training_seeds: [200, 201, 202, 203, 204, 205, 206, 207, 208, 209]
    initial_states: final
    test: null
    reused_by: {}
  - name: metaworld-box-close-final-200-209
    task: metaworld-box-close
    training_seeds: [200, 201, 202, 203, 204, 205, 206, 207, 208, 209]
    initial_states: final
    test: null
    reused_by: {}
  # The set of the planner choosing its step (issue 44): training seeds from 300 on (config.yaml's
  # durations_seeds) and initial states no record had used (episode_seeds.durations), one entry per
  # task; its one test is the task's study of the chosen durations (studies/<task>/durations-final/
  # design.yaml), designed from the development studies before it runs.
  - name: pendulum-durations-300-319
    task: pendulum
    training_seeds: [300, 301, 302, 303, 304, 305, 306, 307, 308, 309, 310, 311, 312, 313, 314, 315, 316, 317, 318, 319]
    initial_states: durations
    test: pendulum/durations-final
    reused_by: {}
  - name: dmc-cartpole-swingup-durations-300-319
    task: dmc-cartpole-swingup
    training_seeds: [300, 301, 302, 303, 304, 305, 306, 307, 308, 309, 310, 311, 312, 313, 314, 315, 316, 317, 318, 319]
    initial_states: durations
    test: null
    reused_by: {}
