<robot name="r"><link name="base"><collision><geometry><box size="0.6 0.4 0.1"/></geometry></collision></link><joint name="j" type="fixed"><parent link="base"/><child link="arm"/></joint></robot>
