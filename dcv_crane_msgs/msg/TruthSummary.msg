# /dcv/truth/summary: the plant's ground truth of one control period, one sample per step
# t_k of the period, in step order.

# stamp: simulation time of the plant at publication (the period's last step, = /clock);
# frame_id: "plant"
std_msgs/Header header

TruthSample[] steps
