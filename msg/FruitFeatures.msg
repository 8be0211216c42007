# Features of the fruit found in one image (paper section 3.3.3).
Header header          # copied from the image the features were computed on
bool found             # false when no region survived segmentation and opening
float64 cog_x          # centre of gravity of the chosen region, image column, px
float64 cog_y          # centre of gravity of the chosen region, image row, px
uint32 size_px         # area of the chosen region, px
uint32 bbox_x          # bounding box of the chosen region: left column, px
uint32 bbox_y          # top row, px
uint32 bbox_width      # px
uint32 bbox_height     # px
uint32 image_width     # width of the analysed image, px
uint32 image_height    # height of the analysed image, px
uint32 num_regions     # regions left after the opening and the shape priors (the largest one is reported)
float32 time_ms        # detection time of this image, ms
string detector        # name of the detector that produced the features
string error           # empty on success, else why the image was rejected (found is false then)
string rejected        # regions the shape priors refused, largest first, '; '-separated (reason, size, position)
