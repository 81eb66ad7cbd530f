description: "the room_with_corner scene (also the built-in world room_with_corner) with 10 desks and tables"
map: room_with_corner.yaml
elevated:
  - {name: "desk1", height_m: 0.79, polygon: [[-8.38, -2.63], [-7.52, -2.63], [-7.52, -1.87], [-8.38, -1.87]]}
  - {name: "desk2", height_m: 1.06, polygon: [[3.28, 2.66], [4.22, 2.66], [4.22, 3.84], [3.28, 3.84]]}
  - {name: "desk3", height_m: 0.67, polygon: [[-3.55, 0.855], [-2.75, 0.855], [-2.75, 1.845], [-3.55, 1.845]]}
  - {name: "desk4", height_m: 0.86, polygon: [[6.345, -3.385], [6.955, -3.385], [6.955, -1.715], [6.345, -1.715]]}
  - {name: "desk5", height_m: 0.74, polygon: [[7.45, 3.66], [8.45, 3.66], [8.45, 4.24], [7.45, 4.24]]}
  - {name: "desk6", height_m: 0.58, polygon: [[-3.0, -5.68], [-2.3, -5.68], [-2.3, -5.02], [-3.0, -5.02]]}
  - {name: "desk7", height_m: 0.52, polygon: [[-4.575, 4.065], [-3.125, 4.065], [-3.125, 5.035], [-4.575, 5.035]]}
  - {name: "desk8", height_m: 0.46, polygon: [[-7.505, -8.74], [-5.795, -8.74], [-5.795, -7.76], [-7.505, -7.76]]}
  - {name: "desk9", height_m: 0.74, polygon: [[-2.11, 7.965], [-1.19, 7.965], [-1.19, 8.735], [-2.11, 8.735]]}
  - {name: "desk10", height_m: 0.85, polygon: [[-6.285, 8.125], [-5.415, 8.125], [-5.415, 8.775], [-6.285, 8.775]]}
