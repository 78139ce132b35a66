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
