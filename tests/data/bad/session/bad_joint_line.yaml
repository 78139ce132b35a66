# celcap annotation session (docs/session-format.md)
format: celcap-session/1
skeleton: human
source:
  frames: ../tests/data/drawings/char1/texture.png
  fps: 24.0
scale: {}
interpolation: spline
frames:
  0:
    key: true
    joints:
      Chest: 247.0 232.0
      Hips: 264.0 397.0
      LeftAnkle: 409.0 549.0
      LeftElbow: 396.0 245.0
      LeftHip: 337.0 390.0
      LeftKnee: 376.0 456.0
      LeftShoulder: 343.0 218.0
      LeftWrist: 449.0 278.0
      Neck: 231.0 oops
      RightAnkle: 138.0 556.0
      RightElbow: 99.0 278.0
      RightHip: 191.0 404.0
      RightKnee: 165.0 476.0
      RightShoulder: 151.0 245.0
      RightWrist: 46.0 311.0
      Spine: 255.5 314.5
# end of celcap session
