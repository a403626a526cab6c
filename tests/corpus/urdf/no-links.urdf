<robot name="r"></robot>
