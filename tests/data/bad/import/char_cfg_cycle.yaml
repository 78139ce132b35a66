height: 10
width: 10
skeleton:
- loc: [1, 2]
  name: a
  parent: b
- loc: [1, 2]
  name: b
  parent: a
