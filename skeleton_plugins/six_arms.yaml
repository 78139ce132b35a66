# A worked example of a new topology (see docs/skeleton-plugins.md): a six-armed character. Three
# shoulder girdles on one spine, each with a left and a right arm.
format: celcap-skeleton/1
id: six_arms
description: A six-armed character (three shoulder girdles on one spine)
units: m
joints:
  - name: Hips
  - {name: Spine,  parent: Hips,  offset: [0, 0.15, 0]}
  - {name: Chest1, parent: Spine, offset: [0, 0.15, 0]}
  - {name: Chest2, parent: Chest1, offset: [0, 0.15, 0]}
  - {name: Chest3, parent: Chest2, offset: [0, 0.15, 0]}
  - {name: Neck,   parent: Chest3, offset: [0, 0.10, 0]}
  - {name: Nose,   parent: Neck,  offset: [0, 0.10, 0.10]}
  - {name: HeadTop, parent: Neck, offset: [0, 0.22, 0]}
  # Lower arms hang from Chest1, middle from Chest2, upper from Chest3.
  - {name: L1Shoulder, parent: Chest1, offset: [0.15, 0.05, 0]}
  - {name: L1Elbow,    parent: L1Shoulder, offset: [0.25, 0, 0], bend: [0, 0, 1]}
  - {name: L1Hand,     parent: L1Elbow, offset: [0.22, 0, 0]}
  - {name: R1Shoulder, parent: Chest1, offset: [-0.15, 0.05, 0]}
  - {name: R1Elbow,    parent: R1Shoulder, offset: [-0.25, 0, 0], bend: [0, 0, 1]}
  - {name: R1Hand,     parent: R1Elbow, offset: [-0.22, 0, 0]}
  - {name: L2Shoulder, parent: Chest2, offset: [0.16, 0.05, 0]}
  - {name: L2Elbow,    parent: L2Shoulder, offset: [0.25, 0, 0], bend: [0, 0, 1]}
  - {name: L2Hand,     parent: L2Elbow, offset: [0.22, 0, 0]}
  - {name: R2Shoulder, parent: Chest2, offset: [-0.16, 0.05, 0]}
  - {name: R2Elbow,    parent: R2Shoulder, offset: [-0.25, 0, 0], bend: [0, 0, 1]}
  - {name: R2Hand,     parent: R2Elbow, offset: [-0.22, 0, 0]}
  - {name: L3Shoulder, parent: Chest3, offset: [0.17, 0.05, 0]}
  - {name: L3Elbow,    parent: L3Shoulder, offset: [0.25, 0, 0], bend: [0, 0, 1]}
  - {name: L3Hand,     parent: L3Elbow, offset: [0.22, 0, 0]}
  - {name: R3Shoulder, parent: Chest3, offset: [-0.17, 0.05, 0]}
  - {name: R3Elbow,    parent: R3Shoulder, offset: [-0.25, 0, 0], bend: [0, 0, 1]}
  - {name: R3Hand,     parent: R3Elbow, offset: [-0.22, 0, 0]}
  - {name: LeftHip,   parent: Hips, offset: [0.10, -0.05, 0]}
  - {name: LeftKnee,  parent: LeftHip, offset: [0, -0.43, 0], bend: [0, 0, -1]}
  - {name: LeftAnkle, parent: LeftKnee, offset: [0, -0.42, 0]}
  - {name: RightHip,  parent: Hips, offset: [-0.10, -0.05, 0]}
  - {name: RightKnee, parent: RightHip, offset: [0, -0.43, 0], bend: [0, 0, -1]}
  - {name: RightAnkle, parent: RightKnee, offset: [0, -0.42, 0]}
segments:
  head: [Nose, HeadTop]
  torso: [Spine, Chest1, Chest2, Chest3, Neck, L1Shoulder, R1Shoulder, L2Shoulder, R2Shoulder, L3Shoulder, R3Shoulder]
  arms: [L1Elbow, L1Hand, R1Elbow, R1Hand, L2Elbow, L2Hand, R2Elbow, R2Hand, L3Elbow, L3Hand, R3Elbow, R3Hand]
  legs: [LeftHip, LeftKnee, LeftAnkle, RightHip, RightKnee, RightAnkle]
rigid_triples:
  - [Neck, Nose, HeadTop]
contacts: [LeftAnkle, RightAnkle]
mirror:
  - [L1Shoulder, R1Shoulder]
  - [L1Elbow, R1Elbow]
  - [L1Hand, R1Hand]
  - [L2Shoulder, R2Shoulder]
  - [L2Elbow, R2Elbow]
  - [L2Hand, R2Hand]
  - [L3Shoulder, R3Shoulder]
  - [L3Elbow, R3Elbow]
  - [L3Hand, R3Hand]
  - [LeftHip, RightHip]
  - [LeftKnee, RightKnee]
  - [LeftAnkle, RightAnkle]
