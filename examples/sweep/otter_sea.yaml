# The Otter pushed ahead (a stated 40 N surge force, 20 s) in a drawn sea: JONSWAP waves of
# significant height 0.3-1.5 m (Tp 5 s, head seas), wind 8 +- 2 m/s from the north (Harris
# gusts), a current of up to 0.3 m/s in each horizontal direction. The phases of each sample's
# waves and gusts follow its seed (docs/environment.md).
vehicle: otter
samples: 20
seed: 7
dt: 0.1
environment:
  current: [{dist: uniform, low: -0.3, high: 0.3}, {dist: uniform, low: -0.3, high: 0.3}, 0]
  waves: {hs: {dist: uniform, low: 0.3, high: 1.5}, tp: 5.0, direction: 3.14159}
  wind: {speed: {dist: normal, mean: 8.0, std: 2.0}, direction: 0.0}
scenario:
  type: command_script
  duration: 20.0
  steps:
    - {t: 0, wrench: [40, 0, 0, 0, 0, 0]}
