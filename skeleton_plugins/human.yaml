# A normal human, about 1.71 m tall, in a T-pose facing the camera (+z toward the viewer, y up,
# the character's left is +x). Three rigid head points as in the paper: neck, nose, head top.
format: celcap-skeleton/1
id: human
description: A normal human (20 joints, metres), with neck, nose and head top as a rigid triple
units: m
joints:
  - name: Hips
  - {name: Spine,         parent: Hips,          offset: [0, 0.12, 0],       segment: waist}
  - {name: Chest,         parent: Spine,         offset: [0, 0.22, 0],       segment: chest}
  - {name: Neck,          parent: Chest,         offset: [0, 0.20, 0],       segment: chest}
  - {name: Nose,          parent: Neck,          offset: [0, 0.10, 0.10],    segment: head}
  - {name: HeadTop,       parent: Neck,          offset: [0, 0.22, -0.02],   segment: head}
  - {name: LeftShoulder,  parent: Chest,         offset: [0.17, 0.16, 0],    segment: chest}
  - {name: LeftElbow,     parent: LeftShoulder,  offset: [0.28, 0, 0],       segment: arms, bend: [0, 0, 1]}
  - {name: LeftWrist,     parent: LeftElbow,     offset: [0.25, 0, 0],       segment: arms}
  - {name: RightShoulder, parent: Chest,         offset: [-0.17, 0.16, 0],   segment: chest}
  - {name: RightElbow,    parent: RightShoulder, offset: [-0.28, 0, 0],      segment: arms, bend: [0, 0, 1]}
  - {name: RightWrist,    parent: RightElbow,    offset: [-0.25, 0, 0],      segment: arms}
  - {name: LeftHip,       parent: Hips,          offset: [0.10, -0.05, 0],   segment: waist}
  - {name: LeftKnee,      parent: LeftHip,       offset: [0, -0.43, 0],      segment: legs, bend: [0, 0, -1]}
  - {name: LeftAnkle,     parent: LeftKnee,      offset: [0, -0.42, 0],      segment: legs}
  - {name: LeftToe,       parent: LeftAnkle,     offset: [0, -0.06, 0.14],   segment: legs}
  - {name: RightHip,      parent: Hips,          offset: [-0.10, -0.05, 0],  segment: waist}
  - {name: RightKnee,     parent: RightHip,      offset: [0, -0.43, 0],      segment: legs, bend: [0, 0, -1]}
  - {name: RightAnkle,    parent: RightKnee,     offset: [0, -0.42, 0],      segment: legs}
  - {name: RightToe,      parent: RightAnkle,    offset: [0, -0.06, 0.14],   segment: legs}
rigid_triples:
  - [Neck, Nose, HeadTop]
  - [Chest, LeftShoulder, RightShoulder]
  - [Hips, LeftHip, RightHip]
contacts: [LeftAnkle, RightAnkle, LeftToe, RightToe]
mirror:
  - [LeftShoulder, RightShoulder]
  - [LeftElbow, RightElbow]
  - [LeftWrist, RightWrist]
  - [LeftHip, RightHip]
  - [LeftKnee, RightKnee]
  - [LeftAnkle, RightAnkle]
  - [LeftToe, RightToe]
