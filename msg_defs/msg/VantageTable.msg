# The arm's named vantage points, published latched at start-up and after every change of its table.
std_msgs/Header header
VantagePoint[] vantages
