name: small
seed: 3
tissue:
  material: porcine_skin
wound:
  shape: u
  width_m: 4.0e-3
