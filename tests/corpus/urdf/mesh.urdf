<robot name="r"><link name="base"><collision><geometry><mesh filename="base.stl"/></geometry></collision></link></robot>
