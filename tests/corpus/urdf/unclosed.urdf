<robot name="r"><link name="base">
