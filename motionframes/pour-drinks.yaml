# Paper 004's four drinks in a row into the glass on the scale, the tilt streamed by a learner
# from the wrist force-torque (`cbmc evaluate --learner phmm`, cbmc.learners.tilt_gmr).
#
# The cup (whichever container the scene holds) is carried upright behind and above the glass
# (as motionframes/pour-glass.yaml), settles over it with its bottom 7-9 cm above the glass's
# top and 5-7 cm behind its centre, then pours four drinks, each a phase `drink-K` followed by
# a 1 s upright pause `pause-K` (paper 004 serves each drink in its own glass; the evaluation
# swaps it during the pause), and backs off upright.
#
# In a drink the tilt is streamed on channel `tilt`: the two tilt rows (e3 = C_T p - C_B p,
# the cup's axis times its height: its x "behind" and z "above" parts), the lip rows (the
# cup's bottom behind and beside the glass, so that the lip stays over the opening while
# tilting, wherever the arm's joint limits let the axis lean), the
# rotational velocity limits and the wait, which the learner keeps long until its drink is
# done and the cup is upright again. Their `initial` values hold the cup upright where it
# settled and end the phase at once: without a learner nothing is poured. The tilt rows have
# gain 10 (the cup follows the streamed tilt within ~0.1 s; so does the row that keeps the
# tilt in the x-z plane), the position rows 3.
# World axes as in pour.yaml: x "behind", y "left", z "above".
# Reference: docs/motion-frames.md, docs/learners.md ("PHMM + GMR").

problem: pour(water, glass, drinks)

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
    description: "Drink 1: tilt, pour and tilt back upright, the tilt streamed from the wrist F/T."
    velocity-limits:
      min-trans-velocity: {learn: -0.1}
      max-trans-velocity: {learn: 0.1}
      min-rot-velocity: {stream: tilt, initial: -1.0}
      max-rot-velocity: {stream: tilt, initial: 1.0}
    constraints:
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
        bounds: {learn: [0.07, 0.09]}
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
  - name: pause-1
    description: "Upright over the glass for 1 s after drink 1 (a fresh glass is served)."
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
      converged: {wait: {learn: 1.0}, delta-v: 0.005, delta-omega: 0.02}
      timeout: 15.0
  - name: drink-2
    description: "Drink 2: tilt, pour and tilt back upright, the tilt streamed from the wrist F/T."
    velocity-limits:
      min-trans-velocity: {learn: -0.1}
      max-trans-velocity: {learn: 0.1}
      min-rot-velocity: {stream: tilt, initial: -1.0}
      max-rot-velocity: {stream: tilt, initial: 1.0}
    constraints:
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
        bounds: {learn: [0.07, 0.09]}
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
  - name: pause-2
    description: "Upright over the glass for 1 s after drink 2 (a fresh glass is served)."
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
      converged: {wait: {learn: 1.0}, delta-v: 0.005, delta-omega: 0.02}
      timeout: 15.0
  - name: drink-3
    description: "Drink 3: tilt, pour and tilt back upright, the tilt streamed from the wrist F/T."
    velocity-limits:
      min-trans-velocity: {learn: -0.1}
      max-trans-velocity: {learn: 0.1}
      min-rot-velocity: {stream: tilt, initial: -1.0}
      max-rot-velocity: {stream: tilt, initial: 1.0}
    constraints:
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
        bounds: {learn: [0.07, 0.09]}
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
  - name: pause-3
    description: "Upright over the glass for 1 s after drink 3 (a fresh glass is served)."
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
      converged: {wait: {learn: 1.0}, delta-v: 0.005, delta-omega: 0.02}
      timeout: 15.0
  - name: drink-4
    description: "Drink 4: tilt, pour and tilt back upright, the tilt streamed from the wrist F/T."
    velocity-limits:
      min-trans-velocity: {learn: -0.1}
      max-trans-velocity: {learn: 0.1}
      min-rot-velocity: {stream: tilt, initial: -1.0}
      max-rot-velocity: {stream: tilt, initial: 1.0}
    constraints:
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
        bounds: {learn: [0.07, 0.09]}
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
