# A slow, careful pour with the lip just above the maker's centre (tests/test_plant.py).
problem: pour(liquid, pancakemaker)
objects:
  cup:
    controlled: true
    geometry:
      cylinder: {radius: 0.05, height: 0.108}
    frames:
      bottom-center: {offset: [0, 0, 0]}
      top-center: {from: bottom-center, offset: [0, 0, 0.108]}
  pancakemaker:
    geometry:
      body: pancakemaker
    frames:
      top-center: {offset: [0, 0, 0]}
phases:
  - name: approach
    velocity-limits:
      min-trans-velocity: -0.25
      max-trans-velocity: 0.25
      min-rot-velocity: -1.0
      max-rot-velocity: 1.0
    constraints:
      - name: bottom-over-maker-x
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: x}
        bounds: [-0.06, -0.05]
      - name: bottom-over-maker-y
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: y}
        bounds: [-0.01, 0.01]
      - name: bottom-over-maker-z
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: z}
        bounds: [0.09, 0.1]
      - name: upright-x
        measure: {kind: relative-position, point: cup.top-center, relative-to: cup.bottom-center, axis: x}
        bounds: [-0.004, 0.004]
      - name: upright-y
        measure: {kind: relative-position, point: cup.top-center, relative-to: cup.bottom-center, axis: y}
        bounds: [-0.004, 0.004]
      - name: upright-z
        measure: {kind: relative-position, point: cup.top-center, relative-to: cup.bottom-center, axis: z}
        bounds: [0.1065, 0.108]
    end: {converged: {wait: 0.3, delta-v: 0.005, delta-omega: 0.02}, timeout: 10}
  - name: tilt-slowly
    velocity-limits:
      min-trans-velocity: -0.03
      max-trans-velocity: 0.03
      min-rot-velocity: -0.35
      max-rot-velocity: 0.35
    constraints:
      - name: lip-over-maker-x
        measure: {kind: relative-position, point: cup.top-center, relative-to: pancakemaker.top-center, axis: x}
        bounds: [-0.01, 0.01]
      - name: lip-over-maker-y
        measure: {kind: relative-position, point: cup.top-center, relative-to: pancakemaker.top-center, axis: y}
        bounds: [-0.01, 0.01]
      - name: lip-over-maker-z
        measure: {kind: relative-position, point: cup.top-center, relative-to: pancakemaker.top-center, axis: z}
        bounds: [0.08, 0.1]
      - name: tilted-x
        measure: {kind: relative-position, point: cup.top-center, relative-to: cup.bottom-center, axis: x}
        bounds: [0.1, 0.108]
      - name: tilted-y
        measure: {kind: relative-position, point: cup.top-center, relative-to: cup.bottom-center, axis: y}
        bounds: [-0.004, 0.004]
      - name: tilted-z
        measure: {kind: relative-position, point: cup.top-center, relative-to: cup.bottom-center, axis: z}
        bounds: [0.015, 0.03]
    end: {timeout: 6}
  - name: tilt-back
    velocity-limits:
      min-trans-velocity: -0.1
      max-trans-velocity: 0.1
      min-rot-velocity: -1.0
      max-rot-velocity: 1.0
    constraints:
      - name: bottom-over-maker-x
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: x}
        bounds: [-0.06, -0.05]
      - name: bottom-over-maker-y
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: y}
        bounds: [-0.01, 0.01]
      - name: bottom-over-maker-z
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: z}
        bounds: [0.09, 0.1]
      - name: upright-x
        measure: {kind: relative-position, point: cup.top-center, relative-to: cup.bottom-center, axis: x}
        bounds: [-0.004, 0.004]
      - name: upright-y
        measure: {kind: relative-position, point: cup.top-center, relative-to: cup.bottom-center, axis: y}
        bounds: [-0.004, 0.004]
      - name: upright-z
        measure: {kind: relative-position, point: cup.top-center, relative-to: cup.bottom-center, axis: z}
        bounds: [0.1065, 0.108]
    end: {converged: {wait: 0.3, delta-v: 0.005, delta-omega: 0.02}, timeout: 6}
