# Two BlueROV2 Heavy, each flown by its own ArduSub SITL (instance 0 on JSON port 9002,
# instance 1 on 9012: `ardusub -I N` moves every port by 10 N), and a third ROV driven by
# thruster commands between them. The world advances when both autopilots answered a frame.
# Run: `marine-sim world ardusub_pair`, then start `ardusub --model JSON -I 0` and `-I 1`.
frame: world
environment:
  seabed_depth: 30.0
vehicles:
  - {name: rov1, vehicle: bluerov2_heavy, start: [0.0, 0.0, 1.0, 0.0],
     autopilot: {type: ardupilot, instance: 0}}
  - {name: rov2, vehicle: bluerov2_heavy, start: [4.0, 0.0, 1.0, 0.0],
     autopilot: {type: ardupilot, instance: 1}}
  - {name: rov3, vehicle: bluerov2_heavy, start: [2.0, 3.0, 1.0, 0.0]}
