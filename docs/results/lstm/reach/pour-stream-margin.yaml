# docs/results/lstm/reach/: motionframes/pour-stream.yaml with one row more in drink-1, every
# joint kept 0.3 rad off its limits (measure kind joint-margin, slack weight 0.1, gain 1/s:
# it yields to the tilt and lip rows), so that the QP's path does not run the wrist into its
# limits short of the tilt a bottle needs. Otherwise the same file.
#
# Paper 000's single pour into the glass on the scale, the tilt streamed by a learner from
# the tilt and the scale (`cbmc evaluate --learner lstm`, `cbmc practice`,
# cbmc.learners.lstm): one pour of a desired volume, from whichever container the scene holds.
#
# The phases are those of motionframes/pour-drinks.yaml with one drink: carry the cup upright
# behind and above the glass, settle over it, pour (`drink-1`: the tilt rows, the lip rows,
# the bottom's height over the glass (a skill that holds the lip just over the rim streams
# it: cbmc.learners.lip_height; others keep its initial 7-9 cm, the demonstrators'), the
# rotational velocity limits and the wait streamed on channel `tilt`; their `initial`
# values hold the cup upright and end the phase at once, so without a learner nothing is
# poured), back off upright. World axes as in pour.yaml: x "behind", y "left", z "above".
# Reference: docs/motion-frames.md, docs/learners.md ("Peephole LSTM").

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
    description: "Carry the cup, upright, to a point above and behind the glass (as pour-glass.yaml's phase 1)."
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
        bounds: {learn: [-0.01, 0.01]}
        gain: 3.0
      - name: cup-bottom-above-glass
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: glass.top-center, axis: z}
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
      converged: {wait: {learn: 0.2}, delta-v: 0.005, delta-omega: 0.02}
      timeout: 15.0
  - name: settle-over-glass
    description: "Hold the cup upright where the drinks begin: its bottom 5-7 cm behind the glass's centre, 7-9 cm above its top."
    velocity-limits:
      min-trans-velocity: {learn: -0.1}
      max-trans-velocity: {learn: 0.1}
      min-rot-velocity: {learn: -1.0}
      max-rot-velocity: {learn: 1.0}
    constraints:
      - name: cup-bottom-behind-glass
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: glass.top-center, axis: x}
        bounds: {learn: [-0.07, -0.05]}
        gain: 3.0
      - name: cup-bottom-left-glass
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: glass.top-center, axis: y}
        bounds: {learn: [-0.01, 0.01]}
        gain: 3.0
      - name: cup-bottom-above-glass
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: glass.top-center, axis: z}
        bounds: {learn: [0.07, 0.09]}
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
      converged: {wait: {learn: 0.5}, delta-v: 0.005, delta-omega: 0.02}
      timeout: 15.0
  - name: drink-1
    description: "The pour: tilt, pour and tilt back upright, the tilt streamed by the learner."
    velocity-limits:
      min-trans-velocity: {learn: -0.1}
      max-trans-velocity: {learn: 0.1}
      min-rot-velocity: {stream: tilt, initial: -1.0}
      max-rot-velocity: {stream: tilt, initial: 1.0}
    constraints:
      - name: joints-clear-of-limits
        measure: {kind: joint-margin}
        bounds: [0.3, 10.0]
        weight: 0.1
      - name: cup-bottom-behind-glass
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: glass.top-center, axis: x}
        bounds: {stream: tilt, initial: [-0.07, -0.05]}
        gain: 3.0
      - name: cup-bottom-left-glass
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: glass.top-center, axis: y}
        bounds: {stream: tilt, initial: [-0.01, 0.01]}
        gain: 3.0
      - name: cup-bottom-above-glass
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: glass.top-center, axis: z}
        bounds: {stream: tilt, initial: [0.07, 0.09]}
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
      converged: {wait: {stream: tilt, initial: 0.3}, delta-v: 0.005, delta-omega: 0.02}
      timeout: 40.0
  - name: back-off
    description: "Back off upright above and behind the glass."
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
        bounds: {learn: [-0.01, 0.01]}
        gain: 3.0
      - name: cup-bottom-above-glass
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: glass.top-center, axis: z}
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
      converged: {wait: {learn: 0.3}, delta-v: 0.005, delta-omega: 0.02}
      timeout: 15.0
