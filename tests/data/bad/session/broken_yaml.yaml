format: celcap-session/1
skeleton: human
frames:
  0:
    joints: [1, 2
