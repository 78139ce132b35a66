height: 10
width: 10
skeleton:
- loc: [1]
  name: root
  parent: null
