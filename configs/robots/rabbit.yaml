model: {urdf: rabbit.urdf}
