    <root BTCPP_format="4">
       <BehaviorTree>
          <Inverter>
            <AlwaysSuccess/>
          </Inverter>
       </BehaviorTree>
    </root>
