# Location of a pixel as a proportion of the image size (0 to 1).
float32 u
float32 v
