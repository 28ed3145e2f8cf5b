# A fast, steep tilt from high up and off to the side of the maker (tests/test_plant.py).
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
      min-trans-velocity: -0.4
      max-trans-velocity: 0.4
      min-rot-velocity: -1.0
      max-rot-velocity: 1.0
    constraints:
      - name: bottom-high-x
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: x}
        bounds: [-0.25, -0.24]
      - name: bottom-high-y
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: y}
        bounds: [-0.01, 0.01]
      - name: bottom-high-z
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: z}
        bounds: [0.4, 0.42]
      - name: upright-x
        measure: {kind: relative-position, point: cup.top-center, relative-to: cup.bottom-center, axis: x}
        bounds: [-0.004, 0.004]
      - name: upright-y
        measure: {kind: relative-position, point: cup.top-center, relative-to: cup.bottom-center, axis: y}
        bounds: [-0.004, 0.004]
      - name: upright-z
        measure: {kind: relative-position, point: cup.top-center, relative-to: cup.bottom-center, axis: z}
        bounds: [0.1065, 0.108]
    end: {converged: {wait: 0.2, delta-v: 0.01, delta-omega: 0.05}, timeout: 10}
  - name: tilt-fast
    velocity-limits:
      min-trans-velocity: -0.2
      max-trans-velocity: 0.2
      min-rot-velocity: -4.0
      max-rot-velocity: 4.0
    constraints:
      - name: bottom-high-x
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: x}
        bounds: [-0.25, -0.22]
      - name: bottom-high-y
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: y}
        bounds: [-0.01, 0.01]
      - name: bottom-high-z
        measure: {kind: relative-position, point: cup.bottom-center, relative-to: pancakemaker.top-center, axis: z}
        bounds: [0.38, 0.44]
      - name: upside-down-x
        measure: {kind: relative-position, point: cup.top-center, relative-to: cup.bottom-center, axis: x}
        bounds: [0.03, 0.06]
      - name: upside-down-y
        measure: {kind: relative-position, point: cup.top-center, relative-to: cup.bottom-center, axis: y}
        bounds: [-0.01, 0.01]
      - name: upside-down-z
        measure: {kind: relative-position, point: cup.top-center, relative-to: cup.bottom-center, axis: z}
        bounds: [-0.108, -0.09]
    end: {timeout: 3}
