# Pouring pancake mix onto a pancake maker: the motion frame of paper 002 (Fig. 2), written out.
#
# Three phases (Sec. IV-C), each with the 14 constraint parameters of Sec. IV-D: the relative
# positions of the three control points (e1 = C_B p - M_T p, e2 = C_T p - M_T p,
# e3 = C_T p - C_B p: 9 numbers), min/max translational and rotational velocity (4) and the
# convergence wait time (1). Every one is a placeholder ("learn") that a learner fills for
# the situation at hand; the value after "learn:" is a documented default, used when no
# learner binds it (bind(..., use_defaults=True)). The defaults are hand-set starting
# points, not learned values. Phases 1 and 3 control [e1; e3] (eq. 15) and phase 2 [e2; e3]
# (eq. 16); the other three relative-position rows are recorded parameters
# ("controlled: false"). World axes: x "behind", y "left", z "above", as in Fig. 2.
# Every controlled row closes a violated bound at 3/s ("gain: 3.0", l_A = 3 (g_l - e)) rather
# than the paper's 1/s: with 1/s a phase needs ~5 s to converge under Algorithm 1's
# delta-v = 5 mm/s, and a slow tilt in phase 1 never reads as a "rotation" event.
# The cup is paper 002's (container paper002-cup of `cbmc containers`); its top centre sits
# "height" up its axis, the height the scene's container has: run with another container and
# the frame is refused. Reference of every key: docs/motion-frames.md.

problem: pour(pancakemix, pancakemaker)

objects:
  cup:
    controlled: true
    description: the pouring container of paper 002
    geometry: {container: paper002-cup}
    frames:
      bottom-center: {offset: [0.0, 0.0, 0.0]}
      top-center: {from: bottom-center, offset: [0.0, 0.0, height]}
  pancakemaker:
    geometry:
      body: pancakemaker
    frames:
      top-center: {offset: [0.0, 0.0, 0.0]}

phases:
  - name: move-above-pancakemaker
    description: "Phase 1 (eq. 15): carry the cup, upright, to a point above and behind the maker."
    velocity-limits:
      min-trans-velocity: {learn: -0.3}
      max-trans-velocity: {learn: 0.3}
      min-rot-velocity: {learn: -1.0}
      max-rot-velocity: {learn: 1.0}
    constraints:
      - name: cup-bottom-behind-maker
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: x}
        bounds: {learn: [-0.07, -0.04]}
        gain: 3.0
      - name: cup-bottom-left-maker
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: y}
        bounds: {learn: [-0.02, 0.02]}
        gain: 3.0
      - name: cup-bottom-above-maker
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: z}
        bounds: {learn: [0.16, 0.2]}
        gain: 3.0
      - name: cup-top-behind-maker
        measure: {kind: relative-position, point: cup.top-center, relative-to: pancakemaker.top-center, axis: x}
        bounds: {learn: [-0.07, -0.04]}
        controlled: false
      - name: cup-top-left-maker
        measure: {kind: relative-position, point: cup.top-center, relative-to: pancakemaker.top-center, axis: y}
        bounds: {learn: [-0.02, 0.02]}
        controlled: false
      - name: cup-top-above-maker
        measure: {kind: relative-position, point: cup.top-center, relative-to: pancakemaker.top-center, axis: z}
        bounds: {learn: [0.27, 0.31]}
        controlled: false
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
        bounds: {learn: [0.106, 0.108]}
        gain: 3.0
    end:
      converged: {wait: {learn: 0.2}, delta-v: 0.005, delta-omega: 0.02}
      timeout: 15.0
  - name: tilt-bottle-down
    description: "Phase 2 (eq. 16): tilt the cup so that its lip is over the maker and liquid flows."
    velocity-limits:
      min-trans-velocity: {learn: -0.05}
      max-trans-velocity: {learn: 0.05}
      min-rot-velocity: {learn: -0.6}
      max-rot-velocity: {learn: 0.6}
    constraints:
      - name: cup-bottom-behind-maker
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: x}
        bounds: {learn: [-0.13, -0.08]}
        controlled: false
      - name: cup-bottom-left-maker
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: y}
        bounds: {learn: [-0.02, 0.02]}
        controlled: false
      - name: cup-bottom-above-maker
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: z}
        bounds: {learn: [0.14, 0.19]}
        controlled: false
      - name: cup-top-behind-maker
        measure: {kind: relative-position, point: cup.top-center, relative-to: pancakemaker.top-center, axis: x}
        bounds: {learn: [-0.03, 0.03]}
        gain: 3.0
      - name: cup-top-left-maker
        measure: {kind: relative-position, point: cup.top-center, relative-to: pancakemaker.top-center, axis: y}
        bounds: {learn: [-0.02, 0.02]}
        gain: 3.0
      - name: cup-top-above-maker
        measure: {kind: relative-position, point: cup.top-center, relative-to: pancakemaker.top-center, axis: z}
        bounds: {learn: [0.1, 0.15]}
        gain: 3.0
      - name: cup-top-behind-bottom
        measure: {kind: relative-position, point: cup.top-center, relative-to: cup.bottom-center, axis: x}
        bounds: {learn: [0.095, 0.104]}
        gain: 3.0
      - name: cup-top-left-bottom
        measure: {kind: relative-position, point: cup.top-center, relative-to: cup.bottom-center, axis: y}
        bounds: {learn: [-0.005, 0.005]}
        gain: 3.0
      - name: cup-top-above-bottom
        measure: {kind: relative-position, point: cup.top-center, relative-to: cup.bottom-center, axis: z}
        bounds: {learn: [0.03, 0.045]}
        gain: 3.0
    end:
      converged: {wait: {learn: 1.0}, delta-v: 0.005, delta-omega: 0.02}
      timeout: 15.0
  - name: tilt-bottle-back
    description: "Phase 3 (eq. 15): tilt the cup back upright above the maker."
    velocity-limits:
      min-trans-velocity: {learn: -0.1}
      max-trans-velocity: {learn: 0.1}
      min-rot-velocity: {learn: -1.5}
      max-rot-velocity: {learn: 1.5}
    constraints:
      - name: cup-bottom-behind-maker
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: x}
        bounds: {learn: [-0.07, -0.04]}
        gain: 3.0
      - name: cup-bottom-left-maker
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: y}
        bounds: {learn: [-0.02, 0.02]}
        gain: 3.0
      - name: cup-bottom-above-maker
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: z}
        bounds: {learn: [0.16, 0.2]}
        gain: 3.0
      - name: cup-top-behind-maker
        measure: {kind: relative-position, point: cup.top-center, relative-to: pancakemaker.top-center, axis: x}
        bounds: {learn: [-0.07, -0.04]}
        controlled: false
      - name: cup-top-left-maker
        measure: {kind: relative-position, point: cup.top-center, relative-to: pancakemaker.top-center, axis: y}
        bounds: {learn: [-0.02, 0.02]}
        controlled: false
      - name: cup-top-above-maker
        measure: {kind: relative-position, point: cup.top-center, relative-to: pancakemaker.top-center, axis: z}
        bounds: {learn: [0.27, 0.31]}
        controlled: false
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
        bounds: {learn: [0.106, 0.108]}
        gain: 3.0
    end:
      converged: {wait: {learn: 0.3}, delta-v: 0.005, delta-omega: 0.02}
      timeout: 15.0
