# Buttons, scroll wheel and lights of one navigator.
string[] button_names
bool[] buttons
uint8 wheel          # wheel position, wraps around
string[] light_names
bool[] lights
