<robot name="r"><link name="base"><collision><geometry><box size="-1 1 1"/></geometry></collision></link></robot>
