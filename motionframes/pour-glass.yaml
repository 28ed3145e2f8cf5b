# Pouring water into a glass on a scale (papers 000, 001, 004 read what was poured from a
# force sensor under the glass): paper 002's three phases (Sec. IV-C) with the glass as the
# target, for `cbmc run motionframes/pour-glass.yaml --scene glass`.
#
# The same 14 constraint parameters per phase as motionframes/pour.yaml (e1 = C_B p - G_T p,
# e2 = C_T p - G_T p, e3 = C_T p - C_B p, with G_T the glass's top centre, the centre of its
# opening; the velocity limits; the convergence wait), every one a placeholder whose value
# after "learn:" is a hand-set default. Phases 1 and 3 hold the cup upright 6-9 cm behind and
# 8-12 cm above the glass's rim; phase 2 tilts it to 65-74 degrees with its top centre up to
# 3 cm behind the opening's centre and 8-11 cm above the rim, so that the lip (~2 cm further
# along the tilt, ~4.5 cm lower) is over the opening (radius 4 cm), 3.5-6.5 cm above it. These
# defaults pour without spilling from a cup a third full; from a fuller one part of the
# faster stream misses the opening and lands around the glass: choosing the tilt for the
# situation is the learners' job. The cup is whichever container the scene holds ("container:
# scene"), its top centre "height" up its axis. The upright phases hold e3's x and y within
# 5 mm (upright for any container) and leave its z to 5-35 cm (any height); the tilt's e3
# defaults are set for paper 002's cup (10.8 cm): for other containers they tilt it further
# or less, and choosing them is the learners' job too.
# World axes as in pour.yaml: x "behind", y "left", z "above".
# Reference: docs/motion-frames.md.

problem: pour(water, glass)

objects:
  cup:
    controlled: true
    description: whichever container the scene holds (--container NAME)
    geometry: {container: scene}
    frames:
      bottom-center: {offset: [0.0, 0.0, 0.0]}
      top-center: {from: bottom-center, offset: [0.0, 0.0, height]}
  glass:
    geometry:
      body: glass
    frames:
      top-center: {offset: [0.0, 0.0, 0.0]}

phases:
  - name: move-behind-glass
    description: "Phase 1 (eq. 15): carry the cup, upright, to a point above and behind the glass."
    velocity-limits:
      min-trans-velocity: {learn: -0.3}
      max-trans-velocity: {learn: 0.3}
      min-rot-velocity: {learn: -1.0}
      max-rot-velocity: {learn: 1.0}
    constraints:
      - name: cup-bottom-behind-glass
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: glass.top-center, axis: x}
        bounds: {learn: [-0.09, -0.06]}
        gain: 3.0
      - name: cup-bottom-left-glass
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: glass.top-center, axis: y}
        bounds: {learn: [-0.02, 0.02]}
        gain: 3.0
      - name: cup-bottom-above-glass
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: glass.top-center, axis: z}
        bounds: {learn: [0.08, 0.12]}
        gain: 3.0
      - name: cup-top-behind-glass
        measure: {kind: relative-position, point: cup.top-center, relative-to: glass.top-center, axis: x}
        bounds: {learn: [-0.09, -0.06]}
        controlled: false
      - name: cup-top-left-glass
        measure: {kind: relative-position, point: cup.top-center, relative-to: glass.top-center, axis: y}
        bounds: {learn: [-0.02, 0.02]}
        controlled: false
      - name: cup-top-above-glass
        measure: {kind: relative-position, point: cup.top-center, relative-to: glass.top-center, axis: z}
        bounds: {learn: [0.19, 0.23]}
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
        bounds: {learn: [0.05, 0.35]}
        gain: 3.0
    end:
      converged: {wait: {learn: 0.2}, delta-v: 0.005, delta-omega: 0.02}
      timeout: 15.0
  - name: tilt-bottle-down
    description: "Phase 2 (eq. 16): tilt the cup so that its lip is over the glass opening and liquid flows."
    velocity-limits:
      min-trans-velocity: {learn: -0.05}
      max-trans-velocity: {learn: 0.05}
      min-rot-velocity: {learn: -0.6}
      max-rot-velocity: {learn: 0.6}
    constraints:
      - name: cup-bottom-behind-glass
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: glass.top-center, axis: x}
        bounds: {learn: [-0.14, -0.1]}
        controlled: false
      - name: cup-bottom-left-glass
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: glass.top-center, axis: y}
        bounds: {learn: [-0.02, 0.02]}
        controlled: false
      - name: cup-bottom-above-glass
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: glass.top-center, axis: z}
        bounds: {learn: [0.04, 0.07]}
        controlled: false
      - name: cup-top-behind-glass
        measure: {kind: relative-position, point: cup.top-center, relative-to: glass.top-center, axis: x}
        bounds: {learn: [-0.03, 0.0]}
        gain: 3.0
      - name: cup-top-left-glass
        measure: {kind: relative-position, point: cup.top-center, relative-to: glass.top-center, axis: y}
        bounds: {learn: [-0.015, 0.015]}
        gain: 3.0
      - name: cup-top-above-glass
        measure: {kind: relative-position, point: cup.top-center, relative-to: glass.top-center, axis: z}
        bounds: {learn: [0.08, 0.11]}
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
    description: "Phase 3 (eq. 15): tilt the cup back upright above and behind the glass."
    velocity-limits:
      min-trans-velocity: {learn: -0.1}
      max-trans-velocity: {learn: 0.1}
      min-rot-velocity: {learn: -1.5}
      max-rot-velocity: {learn: 1.5}
    constraints:
      - name: cup-bottom-behind-glass
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: glass.top-center, axis: x}
        bounds: {learn: [-0.09, -0.06]}
        gain: 3.0
      - name: cup-bottom-left-glass
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: glass.top-center, axis: y}
        bounds: {learn: [-0.02, 0.02]}
        gain: 3.0
      - name: cup-bottom-above-glass
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: glass.top-center, axis: z}
        bounds: {learn: [0.08, 0.12]}
        gain: 3.0
      - name: cup-top-behind-glass
        measure: {kind: relative-position, point: cup.top-center, relative-to: glass.top-center, axis: x}
        bounds: {learn: [-0.09, -0.06]}
        controlled: false
      - name: cup-top-left-glass
        measure: {kind: relative-position, point: cup.top-center, relative-to: glass.top-center, axis: y}
        bounds: {learn: [-0.02, 0.02]}
        controlled: false
      - name: cup-top-above-glass
        measure: {kind: relative-position, point: cup.top-center, relative-to: glass.top-center, axis: z}
        bounds: {learn: [0.19, 0.23]}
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
        bounds: {learn: [0.05, 0.35]}
        gain: 3.0
    end:
      converged: {wait: {learn: 0.3}, delta-v: 0.005, delta-omega: 0.02}
      timeout: 15.0
