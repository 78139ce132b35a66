# Made by `celcap skeleton from-drawing` from tests/data/drawings/char2/char_cfg.yaml: bone lengths are the drawing's
# (pixels), z offsets 0. Edit the offsets' z, segments, contacts to suit the character.
format: celcap-skeleton/1
id: char2
description: 'from an AnimatedDrawings char_cfg.yaml: bone lengths in pixels of the drawing, z offsets 0 (edit them)'
units: null
joints:
- name: root
  parent: null
  offset: null
  segment: null
  bend: null
- name: hip
  parent: root
  offset:
  - 0.0
  - -0.0
  - 0.0
  segment: body
  bend: null
- name: torso
  parent: hip
  offset:
  - 0.0
  - 115.0
  - 0.0
  segment: body
  bend: null
- name: neck
  parent: torso
  offset:
  - 3.0
  - 82.0
  - 0.0
  segment: body
  bend: null
- name: right_shoulder
  parent: torso
  offset:
  - -32.0
  - -0.0
  - 0.0
  segment: arms
  bend: null
- name: right_elbow
  parent: right_shoulder
  offset:
  - -52.0
  - -9.0
  - 0.0
  segment: arms
  bend: null
- name: right_hand
  parent: right_elbow
  offset:
  - -61.0
  - -8.0
  - 0.0
  segment: arms
  bend: null
- name: left_shoulder
  parent: torso
  offset:
  - 33.0
  - -0.0
  - 0.0
  segment: arms
  bend: null
- name: left_elbow
  parent: left_shoulder
  offset:
  - 56.0
  - -4.0
  - 0.0
  segment: arms
  bend: null
- name: left_hand
  parent: left_elbow
  offset:
  - 61.0
  - -9.0
  - 0.0
  segment: arms
  bend: null
- name: right_hip
  parent: root
  offset:
  - -23.0
  - -2.0
  - 0.0
  segment: legs
  bend: null
- name: right_knee
  parent: right_hip
  offset:
  - 4.0
  - -70.0
  - 0.0
  segment: legs
  bend: null
- name: right_foot
  parent: right_knee
  offset:
  - 0.0
  - -60.0
  - 0.0
  segment: legs
  bend: null
- name: left_hip
  parent: root
  offset:
  - 24.0
  - 2.0
  - 0.0
  segment: legs
  bend: null
- name: left_knee
  parent: left_hip
  offset:
  - 5.0
  - -74.0
  - 0.0
  segment: legs
  bend: null
- name: left_foot
  parent: left_knee
  offset:
  - 4.0
  - -60.0
  - 0.0
  segment: legs
  bend: null
rigid_triples:
- - root
  - right_hip
  - left_hip
- - torso
  - neck
  - right_shoulder
- - torso
  - neck
  - left_shoulder
contacts:
- right_hand
- left_hand
- right_foot
- left_foot
mirror:
- - left_shoulder
  - right_shoulder
- - left_elbow
  - right_elbow
- - left_hand
  - right_hand
- - left_hip
  - right_hip
- - left_knee
  - right_knee
- - left_foot
  - right_foot
click_order:
- root
- hip
- torso
- neck
- right_shoulder
- right_elbow
- right_hand
- left_shoulder
- left_elbow
- left_hand
- right_hip
- right_knee
- right_foot
- left_hip
- left_knee
- left_foot
mesh: null
