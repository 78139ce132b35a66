# A Pikachu-like creature: its own topology. A big round head with two long ears, a zigzag tail,
# stubby arms and legs. Standing upright facing the camera, y up.
format: celcap-skeleton/1
id: pikachu
description: A Pikachu-like creature (big head with long ears, zigzag tail, stubby limbs)
units: units
joints:
  - name: Hips
  - {name: Belly,         parent: Hips,          offset: [0, 0.30, 0.05],    segment: body}
  - {name: Neck,          parent: Belly,         offset: [0, 0.25, -0.05],   segment: body}
  - {name: Nose,          parent: Neck,          offset: [0, 0.25, 0.35],    segment: head}
  - {name: HeadTop,       parent: Neck,          offset: [0, 0.60, 0],       segment: head}
  - {name: LeftEarBase,   parent: Neck,          offset: [0.22, 0.55, -0.05], segment: head}
  - {name: LeftEarTip,    parent: LeftEarBase,   offset: [0.25, 0.45, 0],    segment: ears}
  - {name: RightEarBase,  parent: Neck,          offset: [-0.22, 0.55, -0.05], segment: head}
  - {name: RightEarTip,   parent: RightEarBase,  offset: [-0.25, 0.45, 0],   segment: ears}
  - {name: LeftShoulder,  parent: Belly,         offset: [0.20, 0.10, 0.05], segment: body}
  - {name: LeftPaw,       parent: LeftShoulder,  offset: [0.12, -0.10, 0.10], segment: arms}
  - {name: RightShoulder, parent: Belly,         offset: [-0.20, 0.10, 0.05], segment: body}
  - {name: RightPaw,      parent: RightShoulder, offset: [-0.12, -0.10, 0.10], segment: arms}
  - {name: LeftHip,       parent: Hips,          offset: [0.15, -0.05, 0],   segment: body}
  - {name: LeftFoot,      parent: LeftHip,       offset: [0.03, -0.20, 0.12], segment: legs}
  - {name: RightHip,      parent: Hips,          offset: [-0.15, -0.05, 0],  segment: body}
  - {name: RightFoot,     parent: RightHip,      offset: [-0.03, -0.20, 0.12], segment: legs}
  - {name: TailBase,      parent: Hips,          offset: [0, 0.05, -0.20],   segment: tail}
  - {name: TailMid,       parent: TailBase,      offset: [0.15, 0.30, -0.10], segment: tail}
  - {name: TailTip,       parent: TailMid,       offset: [-0.10, 0.35, -0.10], segment: tail}
rigid_triples:
  - [Neck, Nose, HeadTop]
  - [Neck, LeftEarBase, RightEarBase]
  - [Belly, LeftShoulder, RightShoulder]
  - [Hips, LeftHip, RightHip]
contacts: [LeftFoot, RightFoot]
mirror:
  - [LeftEarBase, RightEarBase]
  - [LeftEarTip, RightEarTip]
  - [LeftShoulder, RightShoulder]
  - [LeftPaw, RightPaw]
  - [LeftHip, RightHip]
  - [LeftFoot, RightFoot]
