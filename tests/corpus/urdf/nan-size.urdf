<robot name="r"><link name="base"><collision><geometry><cylinder radius="nan" length="1"/></geometry></collision></link></robot>
