# celcap annotation session (docs/session-format.md)
format: celcap-session/1
skeleton: ./char2-skeleton.yaml
source:
  frames: ../tests/data/drawings/char2/texture.png
  fps: 24.0
scale: {}
interpolation: spline
frames:
  0:
    key: true
    joints:
      hip: 166.0 248.0
      left_elbow: 255.0 137.0
      left_foot: 199.0 380.0
      left_hand: 316.0 146.0
      left_hip: 190.0 246.0
      left_knee: 195.0 320.0
      left_shoulder: 199.0 133.0
      neck: 169.0 51.0
      right_elbow: 82.0 142.0
      right_foot: 147.0 380.0
      right_hand: 21.0 150.0
      right_hip: 143.0 250.0
      right_knee: 147.0 320.0
      right_shoulder: 134.0 133.0
      root: 166.0 248.0
      torso: 166.0 133.0
# end of celcap session
