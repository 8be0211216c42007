# Every fruit region found in one image, for the world model (issue 14). Region i is entry i of each array.
Header header            # copied from the image: stamp of the image, frame_id = its optical frame
uint32 image_width       # width of the analysed image, px
uint32 image_height      # height of the analysed image, px
float64[] centre_x       # centre of gravity of each region, image column, px
float64[] centre_y       # image row, px
float64[] area_px        # area of each region, px
float64[] bbox_x         # bounding box of each region: left column, px
float64[] bbox_y         # top row, px
float64[] bbox_width     # px
float64[] bbox_height    # px
string[] ripeness        # ripeness class of each region (a colour class of the detector, e.g. ripe, unripe)
float64[] mean_red       # mean colour of each region's pixels in the image, [0, 1]
float64[] mean_green     # [0, 1]
float64[] mean_blue      # [0, 1]
float64[] depth          # optional: metric depth of each region's visible surface on its centre ray as the
                         # optical-frame z (kinematic SLAM's), m; 0 = unknown; an empty array = unknown for all
string detector          # name of the detector that produced the regions
