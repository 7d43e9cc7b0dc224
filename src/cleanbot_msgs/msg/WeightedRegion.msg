# A rectangle of the map frame (metres) whose dirt-map cells get a weight in the cleaning policies (thesis Eq. 6.7):
# 1.0 = 100 %, 3.0 = the 300 % of thesis Fig. 6.3c/f. Cells whose centres lie inside take the weight.
float64 min_x
float64 min_y
float64 max_x
float64 max_y
float64 weight
