model: {urdf: rabbit.urdf}
controller: {filter: kalman, two_step: true, sections: [0.025, 0.05, 0.075, 0.1]}
