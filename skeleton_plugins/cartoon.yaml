# A deformed cartoon human: a head as tall as the body below it, short limbs, one segment per
# body part so that each can be exaggerated on its own. T-pose facing the camera, y up.
format: celcap-skeleton/1
id: cartoon
description: A deformed cartoon human (big head, short limbs; one segment per body part)
units: units
joints:
  - name: Hips
  - {name: Chest,         parent: Hips,          offset: [0, 0.45, 0],       segment: torso}
  - {name: Neck,          parent: Chest,         offset: [0, 0.20, 0],       segment: torso}
  - {name: Nose,          parent: Neck,          offset: [0, 0.35, 0.40],    segment: head}
  - {name: HeadTop,       parent: Neck,          offset: [0, 0.95, -0.05],   segment: head}
  - {name: LeftEar,       parent: Neck,          offset: [0.45, 0.45, -0.05], segment: head}
  - {name: RightEar,      parent: Neck,          offset: [-0.45, 0.45, -0.05], segment: head}
  - {name: LeftShoulder,  parent: Chest,         offset: [0.25, 0.10, 0],    segment: torso}
  - {name: LeftElbow,     parent: LeftShoulder,  offset: [0.22, 0, 0],       segment: left_arm, bend: [0, 0, 1]}
  - {name: LeftHand,      parent: LeftElbow,     offset: [0.22, 0, 0],       segment: left_arm}
  - {name: RightShoulder, parent: Chest,         offset: [-0.25, 0.10, 0],   segment: torso}
  - {name: RightElbow,    parent: RightShoulder, offset: [-0.22, 0, 0],      segment: right_arm, bend: [0, 0, 1]}
  - {name: RightHand,     parent: RightElbow,    offset: [-0.22, 0, 0],      segment: right_arm}
  - {name: LeftHip,       parent: Hips,          offset: [0.15, -0.05, 0],   segment: pelvis}
  - {name: LeftKnee,      parent: LeftHip,       offset: [0, -0.28, 0],      segment: left_leg, bend: [0, 0, -1]}
  - {name: LeftFoot,      parent: LeftKnee,      offset: [0, -0.28, 0],      segment: left_leg}
  - {name: LeftToe,       parent: LeftFoot,      offset: [0, -0.05, 0.18],   segment: left_leg}
  - {name: RightHip,      parent: Hips,          offset: [-0.15, -0.05, 0],  segment: pelvis}
  - {name: RightKnee,     parent: RightHip,      offset: [0, -0.28, 0],      segment: right_leg, bend: [0, 0, -1]}
  - {name: RightFoot,     parent: RightKnee,     offset: [0, -0.28, 0],      segment: right_leg}
  - {name: RightToe,      parent: RightFoot,     offset: [0, -0.05, 0.18],   segment: right_leg}
rigid_triples:
  - [Neck, Nose, HeadTop]
  - [Neck, LeftEar, RightEar]
  - [Chest, LeftShoulder, RightShoulder]
  - [Hips, LeftHip, RightHip]
contacts: [LeftFoot, RightFoot, LeftToe, RightToe]
mirror:
  - [LeftEar, RightEar]
  - [LeftShoulder, RightShoulder]
  - [LeftElbow, RightElbow]
  - [LeftHand, RightHand]
  - [LeftHip, RightHip]
  - [LeftKnee, RightKnee]
  - [LeftFoot, RightFoot]
  - [LeftToe, RightToe]
