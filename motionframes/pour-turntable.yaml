# Paper 003's pour onto a moving target: the pancake maker riding the turntable
# (scene kind "turntable"), the pour a tilt profile of four parameters (alpha, omega, t_p,
# alpha_f; cbmc.learners.tilt_profile) streamed on channel `tilt` by a learner
# (`cbmc evaluate --learner svm`: the SVM search of paper 003's Algorithm 1, its refinements
# of Algorithm 2, and paper 002's random forest as the comparison).
#
# Every relative position is to the maker's top centre, posed anew every cycle, and the
# phases' convergence reads the cup's velocity relative to the maker (still over a moving
# target: cbmc.runner.loop). Three phases: carry the cup upright to where the pour begins
# (quickly: gain 6 and a 0.2 s still wait, since every second of the carry is taken from the
# pour's window; at 0.4 rad/s it ends 1.69 s after the start, 2.44 s with gain 3 and 0.5 s),
# low over the maker (the cup's bottom 8-10 cm above its top, was 10-12: a stream that falls
# less spreads less, and a large pour's edge stays on the maker; at a tilt of 88 degrees the
# lip of paper 002's cup, 5 cm in radius, is still 3 cm above it), pour (the tilt rows, the
# lip rows, the rotational velocity limits and the wait streamed; their `initial` values hold
# the cup upright and end the phase at once, so without a learner nothing is poured; the
# event `out-of-reach`, fired when the maker leaves the arm's sector of the table, ends it
# early), back off upright. World axes as in pour.yaml: x
# "behind", y "left", z "above". Reference: docs/motion-frames.md, docs/learners.md
# ("SVM search").

problem: pour(batter, pancakemaker)

objects:
  cup:
    controlled: true
    description: whichever container the scene holds (--container NAME)
    geometry: {container: scene}
    frames:
      bottom-center: {offset: [0.0, 0.0, 0.0]}
      top-center: {from: bottom-center, offset: [0.0, 0.0, height]}
  pancakemaker:
    geometry:
      body: pancakemaker
    frames:
      top-center: {offset: [0.0, 0.0, 0.0]}

phases:
  - name: move-over-maker
    description: "Carry the cup, upright, to where the pour begins: its bottom 5-7 cm behind the maker's centre, 8-10 cm above its top, still relative to the turning maker."
    velocity-limits:
      min-trans-velocity: {learn: -0.3}
      max-trans-velocity: {learn: 0.3}
      min-rot-velocity: {learn: -1.0}
      max-rot-velocity: {learn: 1.0}
    constraints:
      - name: cup-bottom-behind-maker
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: x}
        bounds: {learn: [-0.07, -0.05]}
        gain: 6.0
      - name: cup-bottom-left-maker
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: y}
        bounds: {learn: [-0.01, 0.01]}
        gain: 6.0
      - name: cup-bottom-above-maker
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: z}
        bounds: {learn: [0.08, 0.10]}
        gain: 6.0
      - name: cup-top-behind-bottom
        measure: {kind: relative-position, point: cup.top-center, relative-to: cup.bottom-center, axis: x}
        bounds: {learn: [-0.005, 0.005]}
        gain: 6.0
      - name: cup-top-left-bottom
        measure: {kind: relative-position, point: cup.top-center, relative-to: cup.bottom-center, axis: y}
        bounds: {learn: [-0.005, 0.005]}
        gain: 6.0
      - name: cup-top-above-bottom
        measure: {kind: relative-position, point: cup.top-center, relative-to: cup.bottom-center, axis: z}
        bounds: {learn: [0.05, 0.35]}
        gain: 6.0
    end:
      converged: {wait: {learn: 0.2}, delta-v: 0.005, delta-omega: 0.1}
      timeout: 15.0
  - name: pour
    description: "The pour: tilt to alpha at omega, pour for t_p tilting on to alpha_f, tilt back upright (streamed by the tilt profile); ended early when the maker leaves the reach (event out-of-reach)."
    velocity-limits:
      min-trans-velocity: {learn: -0.1}
      max-trans-velocity: {learn: 0.1}
      min-rot-velocity: {stream: tilt, initial: -1.0}
      max-rot-velocity: {stream: tilt, initial: 1.0}
    constraints:
      - name: cup-bottom-behind-maker
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: x}
        bounds: {stream: tilt, initial: [-0.07, -0.05]}
        gain: 3.0
      - name: cup-bottom-left-maker
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: y}
        bounds: {stream: tilt, initial: [-0.01, 0.01]}
        gain: 3.0
      - name: cup-bottom-above-maker
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: z}
        bounds: {learn: [0.08, 0.10]}
        gain: 3.0
      - name: cup-top-behind-bottom
        measure: {kind: relative-position, point: cup.top-center, relative-to: cup.bottom-center, axis: x}
        bounds: {stream: tilt, initial: [-0.005, 0.005]}
        gain: 10.0
      - name: cup-top-left-bottom
        measure: {kind: relative-position, point: cup.top-center, relative-to: cup.bottom-center, axis: y}
        bounds: {learn: [-0.005, 0.005]}
        gain: 10.0
      - name: cup-top-above-bottom
        measure: {kind: relative-position, point: cup.top-center, relative-to: cup.bottom-center, axis: z}
        bounds: {stream: tilt, initial: [0.05, 0.35]}
        gain: 10.0
    end:
      converged: {wait: {stream: tilt, initial: 0.3}, delta-v: 0.005, delta-omega: 0.1}
      event: out-of-reach
      timeout: 40.0
  - name: back-off
    description: "Back off upright above and behind the maker, following it."
    velocity-limits:
      min-trans-velocity: {learn: -0.1}
      max-trans-velocity: {learn: 0.1}
      min-rot-velocity: {learn: -1.5}
      max-rot-velocity: {learn: 1.5}
    constraints:
      - name: cup-bottom-behind-maker
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: x}
        bounds: {learn: [-0.09, -0.06]}
        gain: 3.0
      - name: cup-bottom-left-maker
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: y}
        bounds: {learn: [-0.01, 0.01]}
        gain: 3.0
      - name: cup-bottom-above-maker
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: z}
        bounds: {learn: [0.08, 0.12]}
        gain: 3.0
      - name: cup-top-behind-bottom
        measure: {kind: relative-position, point: cup.top-center, relative-to: cup.bottom-center, axis: x}
        bounds: {learn: [-0.005, 0.005]}
        gain: 3.0
      - name: cup-top-left-bottom
        measure: {kind: relative-position, point: cup.top-center, relative-to: cup.bottom-center, axis: y}
        bounds: {learn: [-0.005, 0.005]}
        gain: 3.0
      - name: cup-top-above-bottom
        measure: {kind: relative-position, point: cup.top-center, relative-to: cup.bottom-center, axis: z}
        bounds: {learn: [0.05, 0.35]}
        gain: 3.0
    end:
      converged: {wait: {learn: 0.3}, delta-v: 0.005, delta-omega: 0.1}
      timeout: 15.0
