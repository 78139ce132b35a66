format: celcap-skeleton/1
id: bad
joints:
  - name: Hips
  -