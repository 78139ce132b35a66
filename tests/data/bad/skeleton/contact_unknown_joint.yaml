format: celcap-skeleton/1
id: bad
joints:
  - name: Hips
  - {name: Spine, parent: Hips, offset: [0, 1, 0]}
  - {name: Head, parent: Spine, offset: [0, 1, 0]}
contacts: [Foot]
