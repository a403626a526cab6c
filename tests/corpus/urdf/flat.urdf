<robot name="r"><link name="base"><collision><geometry><box size="0 0 1"/></geometry></collision></link></robot>
