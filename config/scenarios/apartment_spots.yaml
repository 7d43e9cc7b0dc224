description: >-
  The apartment with a clean floor and no pollution: the thesis's ch. 7 set-up (Table 7.1), where a few cells
  are made dirty on purpose (the simulator's ~/spread_dirt puts the specks there) and the rest stays clean.
base: apartment
dirt:
  cell_size_m: 0.10
  base_rate_per_h: 0.0
  regions: []
  initial_pollution_h: 0.0
  p_clean: 0.8
